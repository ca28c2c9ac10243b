"""furuta_bench: Test cycles, recording, replay, offline scoring and the furuta command-line tool."""
