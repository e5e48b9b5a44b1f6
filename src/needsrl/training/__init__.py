"""Independent recurrent PPO for every robot (Eqs. 8-10)."""
