"""Runners of a scenario: the node graph (params file, in-process), the synchronous direct runner, the sequencer."""
