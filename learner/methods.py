"""The registry of learning methods: which agent class a ``method`` name (a task's
``--method``, a saved model's ``"method"``) stands for."""

from __future__ import annotations


def agent_classes() -> dict:
    """``{method name: agent class}`` of every method (``saccade-tree``, ``rlvc``)."""
    from learner.agent import SaccadeTreeAgent
    from learner.rlvc import RLVCAgent

    return {agent.method: agent for agent in (SaccadeTreeAgent, RLVCAgent)}


def agent_class(method: str):
    """The agent class for ``method``; a ValueError naming the known methods otherwise."""
    classes = agent_classes()
    if method not in classes:
        raise ValueError(f"unknown method {method!r}; known methods are {sorted(classes)}")
    return classes[method]
