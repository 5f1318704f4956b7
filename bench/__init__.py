"""Benchmarks and the evaluation harness; figures land in docs/BENCHMARKS.md."""
