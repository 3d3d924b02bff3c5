//! Bad URDF input: each a clear error naming the file and the problem, never a panic.

mod common;

use cdsim_controller::{Error, SerialChain};

fn shipped() -> String {
    std::fs::read_to_string(common::urdf_path()).unwrap()
}

#[test]
fn missing_file_names_the_path() {
    let err = SerialChain::from_urdf_file("/nonexistent/arm.urdf", "a", "b").unwrap_err();
    assert!(matches!(err, Error::Urdf { .. }));
    assert!(err.to_string().contains("/nonexistent/arm.urdf"), "{err}");
}

#[test]
fn malformed_xml_names_the_source() {
    let text = shipped().replace("</robot>", "");
    let err = SerialChain::from_urdf_str(&text, "broken.urdf", "lwr_base_link", "lwr_flange")
        .unwrap_err();
    assert!(matches!(err, Error::Urdf { .. }), "{err}");
    assert!(err.to_string().contains("broken.urdf"));
}

#[test]
fn missing_link_is_named() {
    let err =
        SerialChain::from_urdf_str(&shipped(), "x.urdf", "lwr_base_link", "gripper").unwrap_err();
    assert!(
        matches!(err, Error::MissingLink { ref link, .. } if link == "gripper"),
        "{err}"
    );
}

#[test]
fn short_chain_reports_its_dof_count() {
    let err = SerialChain::from_urdf_str(&shipped(), "x.urdf", "lwr_base_link", "lwr_link_6")
        .unwrap_err();
    assert!(
        matches!(
            err,
            Error::DofCount {
                found: 6,
                expected: 7,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn reversed_chain_has_no_path() {
    let err = SerialChain::from_urdf_str(&shipped(), "x.urdf", "lwr_flange", "lwr_base_link")
        .unwrap_err();
    assert!(matches!(err, Error::NoChain { .. }), "{err}");
}

#[test]
fn prismatic_joint_is_unsupported() {
    let text = shipped().replacen(
        r#"<joint name="lwr_joint_4" type="revolute">"#,
        r#"<joint name="lwr_joint_4" type="prismatic">"#,
        1,
    );
    let err =
        SerialChain::from_urdf_str(&text, "x.urdf", "lwr_base_link", "lwr_flange").unwrap_err();
    assert!(
        matches!(err, Error::UnsupportedJoint { ref joint, .. } if joint == "lwr_joint_4"),
        "{err}"
    );
}

#[test]
fn zero_axis_is_rejected() {
    let text = shipped().replacen(r#"<axis xyz="0 -1 0"/>"#, r#"<axis xyz="0 0 0"/>"#, 1);
    let err =
        SerialChain::from_urdf_str(&text, "x.urdf", "lwr_base_link", "lwr_flange").unwrap_err();
    assert!(
        matches!(err, Error::BadJoint { ref joint, .. } if joint == "lwr_joint_2"),
        "{err}"
    );
}

#[test]
fn shipped_urdf_has_the_lwr_limits() {
    let chain = common::lwr();
    let (lo, hi) = chain.position_limits();
    assert!(
        (hi[1] - 120f64.to_radians()).abs() < 1e-6 && (lo[0] + 170f64.to_radians()).abs() < 1e-6
    );
    assert!((chain.velocity_limits()[4] - 3.56047).abs() < 1e-9);
    assert_eq!(chain.joints[0].limits.effort, 176.0);
}
