"""spherify.sim: MuJoCo plant, scenarios, baselines, metrics, plots and the CLI."""
