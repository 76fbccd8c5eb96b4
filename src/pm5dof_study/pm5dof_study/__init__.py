"""Studies over many runs on Dask: specs (spec), one point's run (point), the runner (runner), the command (cli)."""
