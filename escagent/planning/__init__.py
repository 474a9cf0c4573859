"""Search over EscGridEnv: the exact oracle, path planning over believed worlds, skill compilation."""
