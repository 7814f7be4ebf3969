"""The Zenoh bus: configuration, the one session per process, request/reply helpers."""
