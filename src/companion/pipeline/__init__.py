"""The pipeline: what every stage runs on (configuration, the artifact cache, floating-point pins, progress bars); it imports nothing else of the package."""
