"""Application layer: study configs, assignment, participant flow, trial service, export."""
