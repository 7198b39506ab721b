"""The application: the command line, evaluation sweeps, single episodes, the paper reproduction,
policy names and the benchmarks. Nothing below this layer imports it."""
