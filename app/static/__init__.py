"""Static files of the dashboard (CSS, ES modules, vendored libraries), served at /dashboard/static.

A package only so that a non-editable install (the Docker image) ships these files as package data.
"""
