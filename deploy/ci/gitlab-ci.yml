# GitLab CI: the contact-force regression test of cdsim, its JUnit report in the merge request's
# test widget, the recordings and the check's JSON as artifacts. Copy to .gitlab-ci.yml.
stages:
  - check

cdsim-check:
  stage: check
  image: rust:1.95
  timeout: 1h
  cache:
    key:
      files:
        - Cargo.lock
    paths:
      - target/
  script:
    - cargo build --release --bin cdsim
    - mkdir -p out
    - ./target/release/cdsim check assets/scenarios/hole_*.toml --junit out/check.xml --json > out/check.json
    - for s in hole_x hole_y hole_z; do ./target/release/cdsim run assets/scenarios/$s.toml --summary out/$s.json --out out/$s.rrd; done
  artifacts:
    when: always
    paths:
      - out/
    reports:
      junit: out/check.xml
