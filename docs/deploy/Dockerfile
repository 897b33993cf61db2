# The evo image: evod (coordinator and evaluator) and the evo command line, on
# Debian 12 (docs/deploy.md, "The image"). From the repository's root:
#
#   docker build -f docs/deploy/Dockerfile -t evo:latest .
#
# The build stage installs what scripts/setup installs and builds the two
# binaries; the runtime stage installs only the packages holding the shared
# libraries they load (runtime-packages.sh) and runs as an unprivileged user.
FROM debian:12 AS build
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends \
      ca-certificates git nodejs npm
WORKDIR /src
COPY . .
# A build/ copied from the host holds its own absolute paths: start afresh.
RUN rm -rf build && scripts/setup && scripts/build --target evod --target evo && \
    docs/deploy/runtime-packages.sh build/server/evod build/client/evo \
      > /runtime-packages

FROM debian:12-slim
ENV DEBIAN_FRONTEND=noninteractive
COPY --from=build /runtime-packages /tmp/runtime-packages
RUN apt-get update -qq && \
    apt-get install -y -qq --no-install-recommends $(cat /tmp/runtime-packages) && \
    rm -rf /var/lib/apt/lists/* /tmp/runtime-packages && \
    useradd --system --uid 10001 --home-dir /var/lib/evo evo && \
    mkdir -p /var/lib/evo && chown evo:evo /var/lib/evo
COPY --from=build /src/build/server/evod /src/build/client/evo /usr/local/bin/
USER evo
WORKDIR /var/lib/evo
EXPOSE 50051 50052 8080 9464
CMD ["evod", "--help"]
