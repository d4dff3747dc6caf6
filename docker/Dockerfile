# Embody server image: built on debian:bookworm, run from debian:bookworm-slim as a non-root user.
#   docker build -f docker/Dockerfile -t embody-server .        (context: the repository root)
#   docker run -p 8080:8080 embody-server
# Settings are EMBODY_* variables (docker run -e EMBODY_TICK_RATE=90 ...; see embody-server --help).
# Own avatars: mount a folder at /app/assets/avatars (-v "$PWD/my-avatars:/app/assets/avatars:ro").

# ---- build: the C++ server (Release, no tests) ----
FROM debian:bookworm AS build
ARG DEBIAN_FRONTEND=noninteractive
# The -dev packages of scripts/apt-packages.txt that the server build needs (no test frameworks).
RUN apt-get update -q \
 && apt-get install -y -q --no-install-recommends \
      build-essential cmake ninja-build pkg-config ca-certificates \
      libboost1.81-dev libtinygltf-dev libglm-dev nlohmann-json3-dev \
      libspdlog-dev libfmt-dev libssl-dev libhiredis-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY CMakeLists.txt CMakePresets.json ./
COPY common/ common/
COPY protocol/ protocol/
COPY server/ server/
# The build folder is a cache mount: COPY keeps the files' times, so a rebuild after a source change
# recompiles only what changed (docker buildx and podman/buildah keep the cache between builds).
RUN --mount=type=cache,target=/src/build,id=embody-server-build,sharing=locked \
    cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DEMBODY_TESTS=OFF -DEMBODY_SIM=OFF \
 && cmake --build build --target embody-server embody-avatar-worker embody-avatar \
 && mkdir -p /out \
 && strip --strip-debug -o /out/embody-server build/bin/embody-server \
 && strip --strip-debug -o /out/embody-avatar-worker build/bin/embody-avatar-worker \
 && strip --strip-debug -o /out/embody-avatar build/bin/embody-avatar

# ---- web: three.js from the npm registry (node_modules/ stays out of the build context) ----
FROM debian:bookworm-slim AS web
ARG DEBIAN_FRONTEND=noninteractive
RUN apt-get update -q \
 && apt-get install -y -q --no-install-recommends curl ca-certificates openssl \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /web
# docker/ is always there, so the copy works whether or not package.json/package-lock.json exist.
COPY docker/three-version.sh package*.json ./
# Only three.js is served to browsers (/node_modules/three/...): the version package-lock.json pins
# (its tarball checked against the lock's integrity), else package.json's, else the fallback.
ARG THREE_FALLBACK=0.187.0
# Behind a TLS-intercepting proxy: mount its CA bundle for the build and point this at it
# (docker/test.sh does: -v /etc/ssl/certs/ca-certificates.crt:/run/host-ca-certificates.crt:ro).
ARG CURL_CA_BUNDLE=/etc/ssl/certs/ca-certificates.crt
RUN eval "$(sh three-version.sh "$THREE_FALLBACK")" \
 && echo "three@$version" \
 && curl -fsSL --retry 3 -o three.tgz "https://registry.npmjs.org/three/-/three-$version.tgz" \
 && { [ -z "$integrity" ] || [ "sha512-$(openssl dgst -sha512 -binary three.tgz | openssl base64 -A)" = "$integrity" ]; } \
 && mkdir -p node_modules/three \
 && tar -xzf three.tgz -C node_modules/three --strip-components=1 --no-same-owner \
 && rm three.tgz \
 && test -f node_modules/three/build/three.module.js

# ---- runtime ----
FROM debian:bookworm-slim
ARG DEBIAN_FRONTEND=noninteractive
# Runtime libraries of embody-server (ldd: spdlog, fmt, tinygltf, hiredis; libstdc++ is in the base),
# and curl for the health check.
RUN apt-get update -q \
 && apt-get install -y -q --no-install-recommends \
      libspdlog1.10 libfmt9 libtinygltf2d libhiredis0.14 libssl3 ca-certificates curl \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10001 embody \
 && useradd --system --uid 10001 --gid embody --home-dir /app --shell /usr/sbin/nologin embody
WORKDIR /app
COPY --from=build /out/embody-server /out/embody-avatar-worker /out/embody-avatar /app/bin/
# The layout the server expects: <assets>/web, <assets>/avatars, <assets>/../protocol/js, <assets>/../node_modules.
COPY --from=web /web/node_modules/ /app/node_modules/
COPY protocol/js/ /app/protocol/js/
COPY assets/ /app/assets/
# Fails the build when a shared library is missing from this stage.
RUN ! ldd /app/bin/embody-server /app/bin/embody-avatar-worker /app/bin/embody-avatar | grep 'not found' \
 && /app/bin/embody-server --help >/dev/null \
 && install -d -o embody -g embody /app/data
ENV PATH=/app/bin:$PATH \
    EMBODY_HOST=0.0.0.0 \
    EMBODY_PORT=8080 \
    EMBODY_ASSETS=/app/assets
# Uploaded avatars are kept in /app/data (writable by uid 10001).
VOLUME ["/app/assets/avatars", "/app/data"]
EXPOSE 8080
USER embody
STOPSIGNAL SIGTERM
# /healthz answers 200 for "ok" and "degraded" (Redis down: still serving), 503 while stopping.
HEALTHCHECK --interval=10s --timeout=3s --start-period=30s --retries=3 \
  CMD curl -fsS -o /dev/null "http://127.0.0.1:${EMBODY_PORT}/healthz" || exit 1
ENTRYPOINT ["embody-server"]
