"""The master: Scenario (scenario) -> SystemStructure (structure) -> Execution (execution) -> Recorder (recorder), with the observers that watch a run; see docs/architecture.md."""
