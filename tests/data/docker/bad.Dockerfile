# syntax=docker/dockerfile:1
# A Dockerfile with one of each problem docker/lint.mjs must report (tests/CMakeLists.txt).
FROM debian:bookworm
run echo
CMD ["a"]
CMD ['b']
WORKDIR data
