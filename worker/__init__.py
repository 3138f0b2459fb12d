"""Celery workers that run ``sim`` and store results in SQL."""
