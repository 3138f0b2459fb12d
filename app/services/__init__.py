"""What the routes do, apart from HTTP: submission (limits, rows, queueing) and queries."""
