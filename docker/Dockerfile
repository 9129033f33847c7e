# shufa in a container: Debian 12, built with the README's own install script, run from a slim
# image that holds only what the binaries load. Build from the repository root:
#   docker build -f docker/Dockerfile -t shufa .
# or `docker compose -f docker/compose.yaml up --build` (README, "Deploy").

# ---- build: the toolchain, the project, the default classifier -------------------------------
FROM debian:bookworm AS build
ENV DEBIAN_FRONTEND=noninteractive
WORKDIR /opt/shufa
# The dependencies first, so that a change to the sources reuses this layer.
COPY tools/install-deps.sh tools/install-deps.sh
COPY package.json package-lock.json ./
RUN bash tools/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . .
# Only what the image runs (the tests and benchmarks are not built); the build trains the
# default stroke classifier from the corpus (about 2 minutes on 2 cores).
RUN cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo \
 && cmake --build build -j"$(nproc)" \
      --target shufa-server shufa-armsim shufa shufa_default_classifier
# Lays out the runtime files under /stage as they will be in the image (docker/stage-runtime.sh;
# docker/verify-runtime.sh uses the same script for its chroot).
RUN bash docker/stage-runtime.sh /opt/shufa /opt/shufa/build /stage

# ---- runtime: the libraries the binaries load, Mesa's EGL for the preview --------------------
FROM debian:bookworm-slim AS runtime
# The package list (from ldd of the binaries, mapped with dpkg -S) and the user live in
# docker/runtime-setup.sh, shared with docker/verify-runtime.sh.
COPY docker/runtime-packages.txt docker/runtime-setup.sh /tmp/shufa-setup/
RUN bash /tmp/shufa-setup/runtime-setup.sh /tmp/shufa-setup/runtime-packages.txt \
 && rm -rf /tmp/shufa-setup
COPY --from=build /stage/ /
# Every file the binaries read by default is named here: the paths compiled into them point
# into the build stage's source tree.
ENV SHUFA_DATA=/var/lib/shufa \
    SHUFA_LISTEN=0.0.0.0:8080 \
    SHUFA_WEB_DIR=/opt/shufa/web \
    SHUFA_ARMS_BUILTIN=/opt/shufa/assets/arms \
    SHUFA_ARM=/opt/shufa/assets/arms/paper-4dof.json \
    SHUFA_STYLES_BUILTIN=/opt/shufa/assets/styles \
    SHUFA_ORDER_MODEL=/opt/shufa/data/stroke-order.bin \
    SHUFA_CLASSIFIER_MODEL=/opt/shufa/data/stroke-classifier.bin \
    SHUFA_CORPUS_DATASET=/opt/shufa/data/stroke-dataset.json \
    SHUFA_TYPES_TSV=/opt/shufa/data/stroke-types.tsv
USER shufa
WORKDIR /var/lib/shufa
VOLUME ["/var/lib/shufa"]
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 CMD ["shufa-healthcheck"]
ENTRYPOINT ["shufa-entrypoint"]
CMD ["shufa-server"]
