"""furuta_bench: Test cycles, recording, replay and offline scoring of friction-compensation experiments, and the furuta command-line tool."""
