"""escagent: closed-loop LLM agents that discover and verify EscGridEnv's rules.

Import what you need from the subpackages (``escagent.env``, ``escagent.backends``, ...); this
package root stays light so that ``import escagent`` costs nothing.
"""

__version__ = "0.1.0"
