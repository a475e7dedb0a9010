"""Plans as proofs and their baselines: one agent's shortest plan (plan.py), plans through subgoals
(chain.py), re-planning after edits (incremental.py), team plans (agents.py, prioritised.py), the
Q-learning baselines (qlearning.py, team_qlearning.py), the experiment (experiment.py, figures.py)."""

from crl.planning.plan import Plan, Step, describe, explain_unsolvable, plan, to_json, world_of

__all__ = ["Plan", "Step", "describe", "explain_unsolvable", "plan", "to_json", "world_of"]
