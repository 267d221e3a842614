"""Runs: execute specs, write results atomically, record provenance."""
