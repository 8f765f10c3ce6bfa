"""Coaching with sparse expert feedback (the paper's contribution): trajectory correction so far."""
