# One image for every HyReach process (gateway, workers, simulated arm); the service's command
# picks which. CPU only. Build from the repository root:
#   docker build -f docker/Dockerfile -t hyreach .
# The build stage makes the hyreach wheel (every package with the files it reads at run time:
# model weights, scene files; see pyproject.toml's package data); the runtime stage installs
# that wheel, CPU torch and the Debian libraries the binary wheels link against. No source tree
# is copied into the runtime image. tests/docker/test_dockerfile.py checks this file's parts and
# tests/docker/test_wheel.py runs the installed wheel outside the repository.
ARG PYTHON_IMAGE=python:3.11-slim

FROM ${PYTHON_IMAGE} AS build
WORKDIR /src
COPY pyproject.toml README.md ./
COPY hyreach ./hyreach
COPY sim_backend ./sim_backend
COPY workers ./workers
COPY server ./server
COPY clients ./clients
COPY bench ./bench
RUN pip wheel --no-cache-dir --no-deps --wheel-dir /dist .

FROM ${PYTHON_IMAGE} AS runtime
# open3d's libOpen3D links libGL, libEGL, libX11, libusb-1.0, libudev and libidn2 (loaded at
# import, headless or not); numba's OpenMP threading layer wants libgomp. pybullet,
# opencv-python-headless, torch and zenoh bundle what else they need.
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      libgl1 libegl1 libx11-6 libgomp1 libusb-1.0-0 libudev1 libidn2-0 \
 && rm -rf /var/lib/apt/lists/*

# torch (pyproject.toml pins torch==2.13.0) from PyTorch's CPU index first: PyPI's Linux torch
# pulls in the CUDA libraries. The wheel's own install then finds it satisfied.
ARG TORCH_VERSION=2.13.0
ARG TORCH_INDEX_URL=https://download.pytorch.org/whl/cpu
RUN pip install --no-cache-dir --index-url "$TORCH_INDEX_URL" "torch==${TORCH_VERSION}"

COPY --from=build /dist/ /tmp/dist/
RUN pip install --no-cache-dir /tmp/dist/hyreach-*.whl \
 && rm -rf /tmp/dist \
 && python -c "import open3d, cv2, pybullet, torch, zenoh, server.app, server.__main__, \
workers.perception.worker, workers.planning.worker, workers.control.worker, workers.arm.node; \
from workers.control.policy import Pose2ActPolicy; Pose2ActPolicy.load(); \
from workers.perception.detection.classifier import load_classifier; load_classifier()" \
 && hyreach --help > /dev/null \
 && python -m workers.runtime.warmup
# (the last step compiles the numba kernels into site-packages' caches: no container compiles)

# non-root; the job store lives on a volume; relative outputs (out/...) go to its home
RUN useradd --create-home --uid 1000 hyreach && mkdir -p /data && chown hyreach /data
USER hyreach
WORKDIR /home/hyreach
ENV HYREACH_DB_PATH=/data/hyreach.db \
    PYTHONUNBUFFERED=1
EXPOSE 8000
CMD ["python", "-m", "server", "--host", "0.0.0.0", "--port", "8000"]
