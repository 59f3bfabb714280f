"""Which agent class a saved model's ``method`` names."""

from __future__ import annotations


def agent_class(method: str):
    """The agent class for ``method`` (``saccade-tree`` or ``rlvc``)."""
    from learner.agent import SaccadeTreeAgent
    from learner.rlvc import RLVCAgent

    classes = {agent.method: agent for agent in (SaccadeTreeAgent, RLVCAgent)}
    if method not in classes:
        raise ValueError(f"unknown method {method!r}; known methods are {sorted(classes)}")
    return classes[method]
