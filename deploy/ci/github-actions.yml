# GitHub Actions: the contact-force regression test of cdsim on every push, its JUnit report
# shown on the run's page, the recordings and the check's JSON kept as artifacts.
# Copy to .github/workflows/cdsim-check.yml.
name: cdsim check
on:
  push:
  pull_request:
jobs:
  check:
    runs-on: ubuntu-latest
    timeout-minutes: 60
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
      - uses: actions/cache@v4
        with:
          path: |
            ~/.cargo/registry
            target
          key: cdsim-${{ runner.os }}-${{ hashFiles('Cargo.lock') }}
      - name: build
        run: cargo build --release --bin cdsim
      - name: check the shipped baselines
        run: |
          mkdir -p out
          ./target/release/cdsim check assets/scenarios/hole_*.toml --junit out/check.xml --json > out/check.json
      - name: recordings of the three experiments
        if: always()
        run: |
          for s in hole_x hole_y hole_z; do
            ./target/release/cdsim run assets/scenarios/$s.toml --summary out/$s.json --out out/$s.rrd
          done
      - name: publish the JUnit report
        if: always()
        uses: mikepenz/action-junit-report@v4
        with:
          report_paths: out/check.xml
      - name: keep the recordings and the check
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: cdsim-check
          path: out/
