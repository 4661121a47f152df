# Benchmarks arrive with the engine; see bench/README.md.
