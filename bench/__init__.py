"""`pdq-bench`: the benchmarks (solver, loop, viewer) and the paper's evaluation. Nothing in
the runtime packages imports this package."""
