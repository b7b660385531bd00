# The eddy binary in a container image, for deploy/k8s/sweep-job.yaml (or any container
# runtime): build it from the repository's root with
#   docker build -f deploy/Dockerfile -t eddy:latest .
# The build stage needs libclang (iceoryx2's bindings are generated at build time).
FROM rust:1.89-bookworm AS build
RUN apt-get update && apt-get install -y --no-install-recommends clang libclang-dev && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cargo build --release -p eddy-cli && strip target/release/eddy

FROM debian:bookworm-slim
COPY --from=build /src/target/release/eddy /usr/local/bin/eddy
COPY --from=build /src/sweeps /sweeps
WORKDIR /work
ENTRYPOINT ["/usr/local/bin/eddy"]
