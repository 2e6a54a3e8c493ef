"""Checks of an encoder's reward before any RL is spent on it."""
