"""Service tests against real processes and servers: uvicorn, Celery workers, SQLite, PostgreSQL, Redis."""
