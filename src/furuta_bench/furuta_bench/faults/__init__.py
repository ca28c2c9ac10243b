"""Faults the graph must take while it runs: parameter storms (the plan, the judge, the client)."""
