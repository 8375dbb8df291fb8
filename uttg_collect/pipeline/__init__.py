"""Source -> IK -> predictor -> generator -> servo -> env -> recorder, on a simulated or the wall clock."""
