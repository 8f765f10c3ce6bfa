"""TorchRL loss modules of rus_coach (the coached SAC objective arrives with the coaching work)."""
