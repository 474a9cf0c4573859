"""Search over EscGridEnv: the exact simulator and oracle, path planning over believed worlds,
and the action interfaces (lrf, udlr, skills) with skill compilation."""
