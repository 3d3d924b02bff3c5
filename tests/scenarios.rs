//! The shipped scenarios describe the paper's cell: bases facing 1.1 m apart, the hole
//! mouth 0.65 m up between them, the peg tip on the hole axis 20 mm out, pointing in.

use cdsim_controller::stiffness::cartesian_stiffness;
use nalgebra::Vector3;

#[test]
fn shipped_scenarios_start_with_the_peg_on_the_hole_axis() {
    for (name, axis) in cdsim_suite::SHIPPED {
        let scenario = cdsim_suite::load(name);
        assert_eq!(scenario.spec().object.hole_axis.index(), axis, "{name}");
        let cell = scenario.cell();
        let s = cell.state(&scenario.q_init());
        let e = Vector3::ith(axis, 1.0);
        // Tip 20 mm out along the opening direction, on the axis (1 µm from the IK tolerance).
        let p = s.t_obj_tool.translation.vector;
        assert!((p - e * 0.02).norm() < 1e-6, "{name}: tip at {p:?}");
        // Peg axis (tool z) points into the hole: −e in Σ_obj.
        let z_tool = s.t_obj_tool.rotation * Vector3::z();
        assert!((z_tool + e).norm() < 1e-6, "{name}: tool z {z_tool:?}");
        // Mouth in the middle of the cell, 0.65 m above the base plates.
        let mouth = s.t_world_obj.translation.vector;
        assert!(
            (mouth - Vector3::new(0.52, 0.0, 0.65)).norm() < 1e-6,
            "{name}: {mouth:?}"
        );
        // Bases facing each other, 1.1 m apart.
        let d = cell.t_world_base_b.translation.vector - cell.t_world_base_a.translation.vector;
        assert!((d.norm() - 1.1).abs() < 1e-12);
        let facing = (cell.t_world_base_a.rotation * Vector3::x())
            .dot(&(cell.t_world_base_b.rotation * Vector3::x()));
        assert!((facing + 1.0).abs() < 1e-12, "{name}: bases not facing");
    }
}

#[test]
fn shipped_start_postures_are_inside_the_joint_limits_and_nonsingular() {
    for (name, _) in cdsim_suite::SHIPPED {
        let scenario = cdsim_suite::load(name);
        let cell = scenario.cell();
        let q = scenario.q_init();
        let (lo, hi) = cell.arm_a.position_limits();
        for i in 0..14 {
            let j = i % 7;
            assert!(
                q[i] > lo[j] + 0.05 && q[i] < hi[j] - 0.05,
                "{name}: joint {i} at {}",
                q[i]
            );
        }
        let s = cell.state(&q);
        let sv = s.j_rel.svd(false, false).singular_values;
        assert!(
            sv.max() / sv.min() < 100.0,
            "{name}: cond(J_rel) = {}",
            sv.max() / sv.min()
        );
        assert!(cartesian_stiffness(&s.j_rel, &scenario.joint_stiffness(), None).is_ok());
    }
}
