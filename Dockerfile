# The swarm-isac image: the mission service (`swarm-isac serve`) and the stub vehicles
# (`python -m sim`). Used by docker-compose.yml.
#
# It installs through requirements-lock.txt (pip constraints: the versions the suite was
# tested with) and PyTorch's CPU wheel index, as `make demo` and `make test` install: the
# lock pins torch==2.13.0+cpu, which only that index has, so pip never resolves PyPI's
# CUDA torch and its several GB of nvidia-* wheels.
FROM python:3.11-slim
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 \
    SWARM_ISAC_DATA_DIR=/data SWARM_ISAC_POLICIES_DIR=/app/policies
WORKDIR /app
# the package's sources (tests/test_wheel.py builds its wheel from the same list) and the lock
COPY pyproject.toml README.md ./
COPY swarm_isac swarm_isac
COPY sim sim
COPY api api
COPY policies policies
COPY requirements-lock.txt ./
RUN pip install --no-cache-dir -c requirements-lock.txt \
        --extra-index-url https://download.pytorch.org/whl/cpu . \
    && useradd --create-home --uid 1000 swarm \
    && mkdir -p /data && chown swarm /data
USER swarm
EXPOSE 8000
CMD ["swarm-isac", "serve", "--host", "0.0.0.0", "--port", "8000", "--data-dir", "/data"]
