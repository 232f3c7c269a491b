"""The Setpoint FMU: the desired pose and twist of the top member."""
