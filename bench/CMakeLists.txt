# Benchmarks: speed and memory are measured here, never in unit tests.
