# grainflow-server: multi-stage build. Build from the repository root:
#   docker build -f docker/Dockerfile -t grainflow-server .
FROM rust:1.94-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked -p grainflow-server -p grainflow-client \
 && cp target/release/grainflow-server target/release/grainflow /usr/local/bin/

FROM debian:bookworm-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends ca-certificates curl \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --home-dir /data grainflow \
 && mkdir -p /data && chown grainflow /data
COPY --from=build /usr/local/bin/grainflow-server /usr/local/bin/grainflow /usr/local/bin/
COPY cases /opt/grainflow/cases
USER grainflow
ENV GRAINFLOW_DATA_DIR=/data \
    GRAINFLOW_LISTEN=0.0.0.0:8080
VOLUME ["/data"]
EXPOSE 8080
HEALTHCHECK --interval=10s --timeout=3s --start-period=10s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8080/api/v1/health || exit 1
ENTRYPOINT ["grainflow-server"]
