//! Deflected shapes of the links (`ElasticLinkage::beam_shape`).

use ked_fmu::mechanism::Mechanism;
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::{AngleDrivenSimulation, ModelOptions};

#[test]
fn link_shape_is_the_rigid_line_plus_the_elastic_displacement() {
    let mut mechanism = Mechanism::four_bar_benchmark();
    mechanism.set_elements_per_link(2);
    let mut sim = AngleDrivenSimulation::new(mechanism.clone(), ModelOptions::default()).unwrap();
    sim.start_quasi_static(CrankMotion {
        angle: 0.4,
        speed: 62.83,
        acceleration: 0.0,
    })
    .unwrap();
    let x = &sim.state().displacement;
    let rocker = mechanism.link_index("rocker").unwrap();
    let [d, c] = mechanism.link_joints(rocker);
    // Unscaled: 5 nodes evenly spaced on the rigid line from D to C.
    let rigid = sim.fem().beam_shape(rocker, x, 0.0);
    assert_eq!(rigid.len(), 5);
    let dd = sim.joint_position(d);
    assert!((rigid[0][0] - dd[0]).abs() < 1e-12 && (rigid[0][1] - dd[1]).abs() < 1e-12);
    let length = mechanism.links[rocker].length;
    for pair in rigid.windows(2) {
        let step = ((pair[1][0] - pair[0][0]).powi(2) + (pair[1][1] - pair[0][1]).powi(2)).sqrt();
        assert!((step - length / 4.0).abs() < 1e-12, "spacing {step}");
    }
    // Deformed: the midspan node's offset from the chord of the deformed ends, along the
    // link's normal, is the probe's deflection.
    let shape = sim.fem().beam_shape(rocker, x, 1.0);
    let cc = sim.joint_position(c);
    let ends = (shape[0], shape[4]);
    assert!((ends.1[0] - cc[0]).abs() < 1e-12 && (ends.1[1] - cc[1]).abs() < 1e-12);
    let chord_mid = [(ends.0[0] + ends.1[0]) / 2.0, (ends.0[1] + ends.1[1]) / 2.0];
    let axis = [rigid[4][0] - rigid[0][0], rigid[4][1] - rigid[0][1]];
    let normal = [-axis[1] / length, axis[0] / length];
    let offset =
        normal[0] * (shape[2][0] - chord_mid[0]) + normal[1] * (shape[2][1] - chord_mid[1]);
    let probe = sim.probe_by_name("rocker.midspan").unwrap().deflection;
    assert!(probe.abs() > 1e-4, "deflection {probe} m");
    assert!(
        (offset - probe).abs() < 1e-12,
        "shape {offset} m, probe {probe} m"
    );
}
