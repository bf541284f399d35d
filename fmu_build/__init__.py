"""FMU export (pythonfmu) and co-simulation adapters: thin, no maths."""
