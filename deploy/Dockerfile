# The chutesim image for cluster sweeps (deploy/kubernetes/sweep.yaml): the binary and the
# shipped inputs. Build from the repository root:
#   docker build -f deploy/Dockerfile -t chutesim:0.1.0 .
FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked --bin chutesim

FROM debian:bookworm-slim
COPY --from=build /src/target/release/chutesim /usr/local/bin/chutesim
COPY configs /opt/chutesim/configs
WORKDIR /results
ENTRYPOINT ["chutesim"]
