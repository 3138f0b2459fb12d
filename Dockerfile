# One image for the API, the workers and the migration step of docker-compose.yml.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1
WORKDIR /srv/tethernet

COPY pyproject.toml README.md alembic.ini constraints.txt ./
COPY sim ./sim
COPY app ./app
COPY worker ./worker
COPY tethernet ./tethernet
COPY tethernet_client ./tethernet_client
COPY migrations ./migrations
COPY examples ./examples
# numba's on-disk cache of every compiled kernel, written at build time by the same warm-up a worker runs at
# start (sim.warmup: each engine alone and in SIMD lanes), readable by the unprivileged user: a worker of
# this image loads the kernels in seconds instead of compiling them for minutes (1-5 on 2 cores). The warm-up
# runs outside /srv/tethernet so that it imports the installed package, as the `tethernet` command does
# (numba's cache is keyed by the path of each kernel's source file).
ENV NUMBA_CACHE_DIR=/srv/tethernet/numba-cache
RUN pip install -c constraints.txt ".[service]" \
    && useradd --create-home --uid 1000 tethernet \
    && cd / && python -m sim.warmup \
    && chmod -R a+rX "$NUMBA_CACHE_DIR"

USER tethernet
EXPOSE 8000
CMD ["tethernet", "serve", "--host", "0.0.0.0", "--port", "8000"]
