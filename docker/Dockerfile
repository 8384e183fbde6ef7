# Image of the project: same lock file, same set-up script as a developer machine.
#   docker build -f docker/Dockerfile -t hoop .
#   docker run --rm -v "$PWD/runs:/home/hoop/app/runs" hoop      # main job -> runs/
#   docker run --rm hoop bash scripts/run_tests.sh                # tests
FROM python:3.11-slim-bookworm

# Debian bookworm packages. libgomp1: OpenMP runtime that the pin (Pinocchio) wheel links
# against and the slim image lacks; git: for tools that record the source revision.
# Versions are pinned for reproducibility; if Debian drops one from the archive, take
# the current one from `apt-cache policy NAME` in a bookworm container.
ARG GIT_VERSION=1:2.39.5-0+deb12u3
ARG LIBGOMP1_VERSION=12.2.0-14+deb12u1
RUN apt-get update \
    && apt-get install -y --no-install-recommends \
        git="${GIT_VERSION}" \
        libgomp1="${LIBGOMP1_VERSION}" \
    && rm -rf /var/lib/apt/lists/*

# Unprivileged user (numeric uid so that the host can resolve it).
RUN useradd --create-home --uid 1000 --user-group --shell /bin/bash hoop
USER 1000:1000
WORKDIR /home/hoop/app
ENV PIP_NO_CACHE_DIR=1 \
    PYTHONDONTWRITEBYTECODE=1

# Dependencies first (cached layer while requirements.lock is unchanged) ...
COPY --chown=1000:1000 requirements.lock ./
COPY --chown=1000:1000 scripts/ scripts/
RUN bash scripts/setup.sh

# ... then the project itself (editable installs of ros_ws/src/*).
COPY --chown=1000:1000 . .
RUN bash scripts/setup.sh

CMD ["bash", "scripts/run_main.sh"]
