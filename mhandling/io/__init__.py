"""Input and output: scenario files, the SQLite configuration database, the one input loader,
the limits and typed checks of every input file, strict JSON output and the bundled data."""
