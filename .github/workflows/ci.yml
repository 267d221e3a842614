# The test suite and the claims gate, as the README describes them: `make test`, `make check`.
name: ci
on:
  push:
  pull_request:
jobs:
  test:
    runs-on: ubuntu-latest
    strategy:
      fail-fast: false
      matrix:
        python-version: ["3.11", "3.12"]
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: ${{ matrix.python-version }}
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
