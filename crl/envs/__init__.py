"""Real environments planned by crl: their dynamics as shipped `.crl` rules over facts read from their state.

Owns: one module per environment family (`minigrid`), each importing its third-party package only when used, so
`import crl` works without any extra installed.
Does not own: evaluation, proofs or checking; an environment module only reads state into facts and plans back
out of proofs.
"""
