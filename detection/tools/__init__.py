"""Developer tools of the detection app (run as scripts, not imported by the app)."""
