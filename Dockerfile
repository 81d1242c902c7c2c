# The swarm-isac image: the mission service (`swarm-isac serve`) and the stub vehicles
# (`python -m sim`). Used by docker-compose.yml.
FROM python:3.11-slim
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 \
    SWARM_ISAC_DATA_DIR=/data SWARM_ISAC_POLICIES_DIR=/app/policies
WORKDIR /app
COPY pyproject.toml README.md ./
COPY swarm_isac swarm_isac
COPY sim sim
COPY api api
COPY policies policies
RUN pip install --no-cache-dir . && useradd --create-home --uid 1000 swarm \
    && mkdir -p /data && chown swarm /data
USER swarm
EXPOSE 8000
CMD ["swarm-isac", "serve", "--host", "0.0.0.0", "--port", "8000", "--data-dir", "/data"]
