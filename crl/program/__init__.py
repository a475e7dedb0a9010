"""Syntax tree (+ grid facts) -> checked Horn clauses: lowering, safety, arity, strata; queries and goals."""

from crl.program.clauses import Clause
from crl.program.program import Program, build
from crl.program.query import Query, parse_query
from crl.program.strata import Layer, Strata, stratify

__all__ = ["Clause", "Layer", "Program", "Query", "Strata", "build", "parse_query", "stratify"]
