"""The navigator's runtime: judge scheduling (`scheduler`) and the loop that connects it to
grounding, the AC map, the decoders and selection."""
