# mlcp-audit in a container: `docker build -f deploy/Dockerfile -t mlcp-audit .` from the
# repository (deploy/README.md). Stages: `builder` compiles the release binary; `runtime` (the
# default) is a slim Debian with the binary alone, run as a non-root user; `ray` adds it to
# Ray's image for RayJob (deploy/ray/rayjob.yaml; `--target ray`).

FROM rust:1.95-slim-bookworm AS builder
WORKDIR /src
COPY . .
# The lock file pins every dependency; the binary embeds the model and the plot font.
RUN cargo build --release --locked --bin mlcp-audit

FROM rayproject/ray:2.60.0-py311 AS ray
COPY --from=builder /src/target/release/mlcp-audit /usr/local/bin/mlcp-audit
COPY --chown=ray:users deploy/ray/driver.py /home/ray/mlcp-audit/driver.py

FROM debian:bookworm-slim AS runtime
# CA certificates for s3://, gs://, az:// and https:// locations; nothing else is needed (the
# binary links libc, libm and libgcc_s only).
RUN apt-get update \
 && apt-get install -y --no-install-recommends ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --uid 10001 --create-home --shell /usr/sbin/nologin mlcp
COPY --from=builder /src/target/release/mlcp-audit /usr/local/bin/mlcp-audit
USER 10001
WORKDIR /home/mlcp
ENTRYPOINT ["/usr/local/bin/mlcp-audit"]
CMD ["--help"]
