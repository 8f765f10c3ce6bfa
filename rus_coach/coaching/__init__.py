"""Coaching with sparse expert feedback: coach, trajectory correction, reward model, expert policy, program."""
