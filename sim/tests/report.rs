//! `cdsim report`: on each shipped scenario the figures and an `index.html` whose every image
//! loads in a real headless browser (Chromium, which `.ci/run` installs and requires through
//! `CDSIM_REQUIRE_BROWSER=1`; without one, each image is checked as a PNG file on disk).

use std::path::Path;
use std::process::Command;

mod common;
use common::{assets, cdsim};

fn browser() -> Option<String> {
    ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|b| {
            Command::new(b)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        })
        .map(str::to_owned)
}

/// `data-images` and `data-images-loaded` of the page's body after load, as Chromium saw them.
fn images_loaded(browser: &str, index: &Path) -> (usize, usize) {
    let out = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--virtual-time-budget=10000",
            "--dump-dom",
        ])
        .arg(format!("file://{}", index.display()))
        .output()
        .expect("the browser runs");
    let dom = String::from_utf8_lossy(&out.stdout);
    let attr = |name: &str| -> usize {
        dom.split(&format!("{name}=\""))
            .nth(1)
            .and_then(|r| r.split('"').next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no {name} in the page the browser rendered:\n{dom}"))
    };
    (attr("data-images"), attr("data-images-loaded"))
}

#[test]
fn a_report_of_each_shipped_scenario_loads_with_every_image() {
    let dir = tempfile::tempdir().unwrap();
    let required = std::env::var("CDSIM_REQUIRE_BROWSER").is_ok_and(|v| v == "1");
    let browser = browser();
    assert!(
        browser.is_some() || !required,
        "CDSIM_REQUIRE_BROWSER=1 but no chromium on PATH"
    );
    for name in ["hole_x", "hole_y", "hole_z"] {
        let out = dir.path().join(name);
        let scenario = assets().join(format!("scenarios/{name}.toml"));
        let r = cdsim(&[
            "report",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        for f in ["stiffness", "ellipses", "forces", "depth"] {
            let png = std::fs::read(out.join(format!("{f}.png"))).unwrap();
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{name}/{f}.png");
            assert!(png.len() > 10_000, "{name}/{f}.png is {} bytes", png.len());
            let svg = std::fs::read_to_string(out.join(format!("{f}.svg"))).unwrap();
            assert!(svg.starts_with("<svg"), "{name}/{f}.svg");
        }
        let index = out.join("index.html");
        let html = std::fs::read_to_string(&index).unwrap();
        assert!(
            html.contains("e_K final") && html.contains("the paper"),
            "{html}"
        );
        if name == "hole_x" {
            assert!(
                html.contains("30.0 %"),
                "the paper's 30 % beside hole_x's e_K"
            );
        }
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["scenario"], name);
        if let Some(b) = &browser {
            assert_eq!(
                images_loaded(b, &index),
                (4, 4),
                "{name}: every image loaded"
            );
        }
    }
}
