"""A servo hand on a pseudo-terminal: answers the real protocols as the servos of a hand file."""
