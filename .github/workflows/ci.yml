# For forks hosted on GitHub: the suite and the site, on a fresh Debian 12 that has only
# python3, as the README promises. (This repository's own CI is .ci/run, which runs
# `make test`; this file changes nothing there.) `make test` installs the Debian packages it
# needs (scripts/system-deps.sh: GL, Chromium, npm) and builds the site once
# (tests/test_site.py); `make docs` then rebuilds it from the notebook cache, and the built
# site is kept as an artifact.
name: ci
on:
  push:
  pull_request:
jobs:
  test-and-docs:
    runs-on: ubuntu-latest
    container: debian:12
    timeout-minutes: 60
    steps:
      - name: python3, make and git (the rest comes from make)
        run: |
          apt-get update -qq
          apt-get install -y -qq --no-install-recommends python3 python3-venv make git ca-certificates
      - uses: actions/checkout@v4
      - name: make test
        run: make test
      - name: make docs
        run: make docs
      - uses: actions/upload-artifact@v4
        with:
          name: site
          path: docs/_build/html
