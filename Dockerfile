# One image for the API, the workers and the migration step of docker-compose.yml.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1
WORKDIR /srv/tethernet

COPY pyproject.toml README.md alembic.ini constraints.txt ./
COPY sim ./sim
COPY app ./app
COPY worker ./worker
COPY migrations ./migrations
COPY examples ./examples
RUN pip install -c constraints.txt ".[service]" \
    && useradd --create-home --uid 1000 tethernet \
    && python -c "import sim; sim.simulate(sim.Scenario())"  # compile and cache the numba kernels in the image

USER tethernet
EXPOSE 8000
CMD ["tethernet", "serve", "--host", "0.0.0.0", "--port", "8000"]
