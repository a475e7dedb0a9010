"""Exports of proof.json to other checkers: `coq` writes a Coq .v file whose acceptance by coqc re-checks the proof.

Owns only translations. An export reads a proof with `crl.checker`'s schema (so a malformed file is refused with
the same message the checker gives) and decides nothing itself: the target's kernel is a second, independent
checker of the same file.
"""

from crl.export.coq import ExportError, export_coq

__all__ = ["ExportError", "export_coq"]
