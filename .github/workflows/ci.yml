# The test suite and the claims gate, as the README describes them: `make test`, `make check`.
name: ci
on:
  push:
  pull_request:
# A newer push to the same branch (or pull request) cancels the run it supersedes.
concurrency:
  group: ci-${{ github.workflow }}-${{ github.event.pull_request.number || github.ref }}
  cancel-in-progress: true
jobs:
  test:
    runs-on: ubuntu-latest
    # The install (minutes with an empty pip cache), the suite and the gate take well under
    # this; a run that hangs is stopped instead of holding a runner for six hours.
    timeout-minutes: 60
    strategy:
      fail-fast: false
      matrix:
        python-version: ["3.11", "3.12"]
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: ${{ matrix.python-version }}
          # pip's download cache, keyed by the lock (make builds .venv from it)
          cache: pip
          cache-dependency-path: requirements.lock
      - name: make test
        run: make test
      - name: make check
        run: make check
      - name: keep the report with the files its links need, its screenshots and the claims gate's JUnit report
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: rwp-py${{ matrix.python-version }}
          path: |
            results/report.html
            results/claims.html
            results/provenance.html
            results/claims.csv
            results/figures/*.html
            results/figures/*.png
            results/*/*.png
            build/claims-junit.xml
            build/report-*.png
          if-no-files-found: warn
