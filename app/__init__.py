"""tethernet's service: FastAPI application, database layer, dashboard."""
