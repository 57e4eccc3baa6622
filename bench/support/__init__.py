"""What several benchmarks share: throw-away servers, waiting, the browser."""
