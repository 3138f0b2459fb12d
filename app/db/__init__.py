"""The database layer: models, sessions and the compact array encoding. Shared by the API and workers."""
