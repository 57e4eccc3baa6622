"""Object events: one per tracked object, with its lifecycle, votes, trajectory and motion."""
