# .github/workflows/sil.yml of a project that tests its own controller or airframe against trirotor-sil.
# Copy it, point `pip install` at the trirotor-sil you use, and keep your tests under tests/sil/.
name: SIL tests
on: [push, pull_request]

jobs:
  sil:
    runs-on: ubuntu-latest
    timeout-minutes: 30
    strategy:
      fail-fast: false
      matrix:
        airframe: [tilt_tri_2dof, tilt_tri_1dof, skew_tri_3in]
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
          cache: pip
      - name: Install trirotor-sil and pytest
        run: |
          python -m pip install --upgrade pip
          pip install "trirotor-sil @ git+https://github.com/your-org/trirotor-sil@main" pytest
      - name: SIL tests on ${{ matrix.airframe }}
        # every_airframe tests run on the matrix's airframe only; the others keep their own
        run: >
          pytest examples/ -q
          --tri-airframe ${{ matrix.airframe }}
          --junitxml=reports/sil-${{ matrix.airframe }}.xml
          --tri-artifacts=reports/artifacts
      - name: Keep the report, the metrics and the tlogs of failed tests
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: sil-${{ matrix.airframe }}
          path: reports/
