# syntax=docker/dockerfile:1
#
# Tessel's render service as a container: a multi-stage build (a Rust toolchain builds the
# release binary and the browser preview; a slim runtime runs it as a non-root user).
#
#   docker build -t tessel .
#   docker run --rm -p 8080:8080 tessel
#
# Configuration is by TESSEL_* environment variables (or flags after `serve`); DEPLOY.md lists
# them all and shows N replicas behind a load balancer.

ARG RUST_VERSION=1.95

# ---------------------------------------------------------------------------------- build
FROM rust:${RUST_VERSION}-slim-bookworm AS build
WORKDIR /src

# The whole workspace (every member must be present for cargo to load it). The server embeds
# the default scene and its assets (fixtures/default/, fixtures/gltf/Duck.glb) at compile time.
COPY Cargo.toml Cargo.lock rustfmt.toml ./
COPY core core
COPY server server
COPY web-ui web-ui
COPY tests tests
COPY fixtures fixtures

# >>> PREVIEW (owned by the preview, web-ui/): build the egui preview to static files in
# >>> web-ui/dist before the server is built (the server serves it at `/`). Replace the
# >>> placeholder below with the preview's build, for example:
# >>>   RUN rustup target add wasm32-unknown-unknown && ./web-ui/build/build.sh --release
RUN mkdir -p web-ui/dist
# <<< PREVIEW

RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    cargo build --release --locked -p tessel-server \
    && install -D target/release/tessel /out/tessel

# -------------------------------------------------------------------------------- runtime
FROM debian:bookworm-slim AS runtime
RUN useradd --system --uid 10001 --user-group --no-create-home --shell /usr/sbin/nologin tessel
COPY --from=build /out/tessel /usr/local/bin/tessel
# >>> PREVIEW: the preview's static files, for a server that reads them at run time.
COPY --from=build /src/web-ui/dist /usr/share/tessel/preview
# <<< PREVIEW

USER tessel:tessel
WORKDIR /tmp
# Listen on every interface inside the container; logs (one line per request) go to stderr.
ENV TESSEL_ADDR=0.0.0.0:8080 \
    TESSEL_LOG=info
EXPOSE 8080
# SIGTERM: answer 503 to new work, finish the renders in flight, exit 0.
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/tessel"]
CMD ["serve"]
