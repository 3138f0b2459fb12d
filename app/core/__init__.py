"""Cross-cutting service code: settings and error responses."""
