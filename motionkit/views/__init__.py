"""Looking at motions: Rerun recordings, MuJoCo-rendered filmstrips, plots."""
