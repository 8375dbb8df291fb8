"""Input sources: scripted operator, recordings, network pose streams, LeRobot leader arms (see ``base``)."""
