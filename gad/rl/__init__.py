"""Reinforcement learning: networks, PPO, the on-policy runner and its curricula, logging, the teacher."""
