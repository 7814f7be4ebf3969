"""Gateway service: HTTP API and operator web terminal."""
