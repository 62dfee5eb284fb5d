# The toast-rt image for cluster jobs (scripts/k8s/dataset-job.yaml; docs/cluster.md):
# Debian bookworm, the Rust toolchain from rustup, scripts/setup.sh (Debian packages,
# IPOPT 3.14 + MUMPS 5.7 into .deps/, the pipeline's binaries), then the trainer
# (toast-predictor with its default `train` feature) and toast-lab. The run stage keeps
# the four binaries (IPOPT is linked in statically), the scripts and the shipped models.
#
#   docker build -t toast-rt:latest .
#   docker run --rm toast-rt:latest toast-solver dataset --problem rover --samples 40 --out /work/rover
FROM debian:bookworm AS build
ARG RUST_VERSION=1.95.0
# Unpinned Debian packages (hadolint DL3008), as scripts/setup.sh installs them: bookworm's
# versions change only by its stable and security updates.
# hadolint ignore=DL3008
RUN apt-get update \
 && apt-get install -y --no-install-recommends ca-certificates curl \
 && rm -rf /var/lib/apt/lists/*
ENV RUSTUP_HOME=/usr/local/rustup CARGO_HOME=/usr/local/cargo PATH=/usr/local/cargo/bin:$PATH
SHELL ["/bin/bash", "-o", "pipefail", "-c"]
RUN curl --proto '=https' --tlsv1.2 -sSf https://sh.rustup.rs \
    | sh -s -- -y --no-modify-path --profile minimal --default-toolchain "$RUST_VERSION"
WORKDIR /src
COPY . .
# setup.sh builds the pipeline's binaries without training; the second build adds the
# trainer (the same binary name: it also serves) and the lab.
RUN scripts/setup.sh \
 && cargo build --release --locked -p toast-predictor -p toast-lab --bins \
 && mkdir -p /opt/toast-rt/bin \
 && cp target/release/toast-solver target/release/toast-predictor target/release/toast-simulator \
       target/release/toast-lab /opt/toast-rt/bin/

FROM debian:bookworm-slim
# The binaries need libstdc++ and libgcc only (IPOPT, MUMPS and LAPACK are linked in);
# util-linux has taskset (scripts/run.sh pins), fonts-dejavu-core the figures' font,
# python3 runs scripts/compare-cv.py.
# hadolint ignore=DL3008
RUN apt-get update \
 && apt-get install -y --no-install-recommends libstdc++6 libgcc-s1 util-linux fonts-dejavu-core python3 procps \
 && rm -rf /var/lib/apt/lists/*
COPY --from=build /opt/toast-rt/bin /opt/toast-rt/bin
COPY scripts /opt/toast-rt/scripts
COPY models /opt/toast-rt/models
ENV TOAST_ROOT=/opt/toast-rt TOAST_BIN=/opt/toast-rt/bin PATH=/opt/toast-rt/bin:$PATH
WORKDIR /work
