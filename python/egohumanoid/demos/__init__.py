"""Demonstrators: synthetic humans (and, later, the robot teleoperator) that produce episodes in the
formats real hardware records."""
