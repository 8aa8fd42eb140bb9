"""Plumbing the simulation needs but which is not the model: errors, config paths, YAML with line
numbers, CSV logs, the allocator setting for big batches. Nothing here knows any physics."""
