"""Semi-naive evaluation with hash indexes and provenance, and its incremental maintenance: relation, joins, compile, evaluate, maintain (with bounded, its stop-at-goal view), model."""

from crl.engine.evaluate import evaluate
from crl.engine.model import Model
from crl.engine.relation import Relation

__all__ = ["Maintained", "Model", "Relation", "evaluate"]


def __getattr__(name: str):
    # Incremental maintenance is imported when first asked for: one-shot commands never need it.
    if name == "Maintained":
        from crl.engine.maintain import Maintained

        return Maintained
    raise AttributeError(f"module 'crl.engine' has no attribute {name!r}")
