# One image for every HyReach process (gateway, workers, simulated arm); the service's command
# picks which. CPU only. Build from the repository root:
#   docker build -f docker/Dockerfile -t hyreach .
FROM python:3.11-slim

# open3d needs libusb-1.0 and libgomp; pybullet and opencv-headless need nothing more.
RUN apt-get update \
 && apt-get install -y --no-install-recommends libusb-1.0-0 libgomp1 \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /app
COPY pyproject.toml README.md ./
COPY hyreach ./hyreach
COPY sim_backend ./sim_backend
COPY workers ./workers
COPY server ./server
COPY clients ./clients
# PIP_EXTRA_INDEX_URL may point pip at a CPU-only torch wheel index (a much smaller image)
ARG PIP_EXTRA_INDEX_URL=""
RUN PIP_EXTRA_INDEX_URL="$PIP_EXTRA_INDEX_URL" pip install --no-cache-dir .

# non-root; the job store lives on a volume
RUN useradd --create-home --uid 1000 hyreach && mkdir -p /data && chown hyreach /data
USER hyreach
ENV HYREACH_DB_PATH=/data/hyreach.db \
    PYTHONUNBUFFERED=1
EXPOSE 8000
CMD ["python", "-m", "server", "--host", "0.0.0.0", "--port", "8000"]
