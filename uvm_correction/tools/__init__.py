"""Command-line tools: the graph runner, the offline simulator, the envelope sweep, the parameter tables."""
