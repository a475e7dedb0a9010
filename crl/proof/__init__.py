"""Proofs out of provenance: DAG extraction (extract.py), goals proved alone or in a chain
(prove.py), summaries (summary.py), encodings (encode.py) and certificates (certify.py)."""

from __future__ import annotations

from crl.proof.encode import compare_program, program_digest, program_json, proof_json
from crl.proof.extract import Lemmas, Node, Proof, extract, extract_into, instantiate
from crl.proof.prove import ChainProof, GoalSegment, prove, prove_chain
from crl.proof.summary import summarize, summarize_json

__all__ = ["ChainProof", "GoalSegment", "Lemmas", "Node", "Proof", "compare_program", "extract", "extract_into", "instantiate",
           "program_digest", "program_json", "proof_json", "prove", "prove_chain", "summarize", "summarize_json"]
