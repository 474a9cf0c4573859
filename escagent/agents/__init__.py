"""Agents: the thesis' single-shot baseline, the closed-loop agents and the non-LLM yardsticks."""

from .base import AGENTS, Agent, TurnObserver, make_agent

__all__ = ["AGENTS", "Agent", "TurnObserver", "make_agent"]
