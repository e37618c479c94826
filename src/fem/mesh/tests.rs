//! The joints' dof-sharing rules on meshes built by hand, against beam theory: statics of
//! welded frames, a node on a ground guide and a pin between beams.
//!
//! References: the tip compliance of a Timoshenko frame by the unit-load method, with the
//! complementary energy integral of M^2/(2 EI) + N^2/(2 EA) + V^2/(2 kGA) along the members
//! (Simpson's rule, exact for the quadratic integrands of tip loads). The 3-node element with
//! reduced shear integration is nodally exact for end-loaded members, so the references hold
//! to round-off.

use super::*;
use crate::fem::assembly::{ElasticLinkage, FemOptions};
use crate::motion::LinkMotion;

/// Steel, 20 mm x 50 mm (deep enough for the shear term to matter at 1 m) [SI].
fn steel() -> BeamProperties {
    let (b, h, e, g, rho) = (0.02, 0.05, 2.1e11, 8.1e10, 7850.0);
    let (area, second_moment) = (b * h, b * h * h * h / 12.0);
    BeamProperties {
        axial_stiffness: e * area,
        bending_stiffness: e * second_moment,
        shear_stiffness: 5.0 / 6.0 * g * area,
        mass_per_length: rho * area,
        rotary_inertia_per_length: rho * second_moment,
    }
}

fn beam(body: usize, start: [f64; 2], direction: [f64; 2], length: f64, elements: usize) -> Beam {
    Beam {
        name: format!("beam{start:?}"),
        body,
        start,
        direction,
        length,
        elements,
        properties: steel(),
        outer_fibre: 0.025,
        youngs_modulus: 2.1e11,
    }
}

/// Clamps `node`: a ground pivot plus a prescribed rotation.
fn clamp(mesh: &mut Mesh, node: NodeRef) -> PrescribedDof {
    mesh.add_joint("clamp", JointKind::GroundPivot, &[node]);
    mesh.prescribe_rotation("clamp", node)
}

/// The model at rest with every body at angle `angle` about the origin.
fn model(mesh: &Mesh, angle: f64) -> ElasticLinkage {
    let mut fem = ElasticLinkage::new(mesh, FemOptions::default()).unwrap();
    let motions = vec![
        LinkMotion {
            angle,
            ..Default::default()
        };
        mesh.bodies.len()
    ];
    fem.set_configuration(&motions).unwrap();
    fem
}

/// Static displacements K x = f for global nodal loads (node, [F_x, F_y, M]) [m, rad].
fn solve(fem: &mut ElasticLinkage, loads: &[(NodeRef, [f64; 3])]) -> Vec<f64> {
    let mut f = vec![0.0; fem.free_dofs()];
    for (node, [fx, fy, m]) in loads {
        let d = fem.node_dofs(*node);
        let [c, s] = d.basis.unwrap_or([1.0, 0.0]);
        let local = [c * fx + s * fy, -s * fx + c * fy, *m];
        for (id, value) in [d.translations[0], d.translations[1], d.rotation]
            .into_iter()
            .zip(local)
        {
            if id < f.len() {
                f[id] += value;
            }
        }
    }
    fem.stiffness_solve(&mut f).unwrap();
    f
}

/// Global (u, v, psi) of a node [m, m, rad].
fn displacement(fem: &ElasticLinkage, node: NodeRef, x: &[f64]) -> [f64; 3] {
    let d = fem.node_dofs(node);
    let [u, v] = d.global_translation(x);
    [u, v, x.get(d.rotation).copied().unwrap_or(0.0)]
}

/// Flexibility [m/N, rad/(N m), ...] of the tip of a clamped chain of straight members for
/// the tip load (F_x, F_y, M) in the global frame, by the unit-load method. Each member:
/// (start, unit direction, length); the tip is the last member's end.
fn frame_flexibility(members: &[([f64; 2], [f64; 2], f64)], p: &BeamProperties) -> [[f64; 3]; 3] {
    let (start, direction, length) = *members.last().unwrap();
    let tip = [
        start[0] + length * direction[0],
        start[1] + length * direction[1],
    ];
    let mut c = [[0.0; 3]; 3];
    for &(a, d, l) in members {
        // Section resultants at the point s along the member for unit loads k = 0, 1, 2:
        // moment (tip - r) x F + M, axial F . d, shear F . n.
        let resultants = |s: f64| -> [[f64; 3]; 3] {
            let r = [a[0] + s * d[0], a[1] + s * d[1]];
            let arm = [tip[0] - r[0], tip[1] - r[1]];
            let n = [-d[1], d[0]];
            [[-arm[1], arm[0], 1.0], [d[0], d[1], 0.0], [n[0], n[1], 0.0]]
        };
        let stiffness = [p.bending_stiffness, p.axial_stiffness, p.shear_stiffness];
        for (s, w) in [(0.0, 1.0), (0.5 * l, 4.0), (l, 1.0)] {
            let q = resultants(s);
            for i in 0..3 {
                for j in 0..3 {
                    for k in 0..3 {
                        c[i][j] += w * l / 6.0 * q[k][i] * q[k][j] / stiffness[k];
                    }
                }
            }
        }
    }
    c
}

fn assert_close(value: f64, reference: f64, scale: f64, what: &str) {
    assert!(
        (value - reference).abs() <= 1e-9 * scale,
        "{what}: {value:e} against {reference:e}"
    );
}

/// An L of two beams welded at the corner, clamped at one end, loaded at the other: the tip
/// moves and turns as the Timoshenko frame, for loads along and across either leg and a
/// moment, with the body turned by any angle.
#[test]
fn welded_l_cantilever_matches_timoshenko_frame_theory() {
    let (l1, l2) = (1.0, 0.6);
    for angle in [0.0, 0.4] {
        let mut mesh = Mesh::default();
        let body = mesh.add_body("L");
        let horizontal = mesh.add_beam(beam(body, [0.0, 0.0], [1.0, 0.0], l1, 2));
        let vertical = mesh.add_beam(beam(body, [l1, 0.0], [0.0, 1.0], l2, 3));
        let corner = [mesh.end(horizontal), mesh.start(vertical)];
        mesh.add_joint("corner", JointKind::Weld, &corner);
        let root = mesh.start(horizontal);
        clamp(&mut mesh, root);
        let tip = mesh.end(vertical);
        let mut fem = model(&mesh, angle);
        // 9 + 13 nodes' dofs, 2 translations and a rotation merged at the corner, 3 held.
        assert_eq!(fem.total_dofs(), 3 * (5 + 7) - 3);
        assert_eq!(fem.free_dofs(), fem.total_dofs() - 3);
        let (s, c) = angle.sin_cos();
        let turn = |v: [f64; 2]| [c * v[0] - s * v[1], s * v[0] + c * v[1]];
        let members = [
            ([0.0, 0.0], turn([1.0, 0.0]), l1),
            (turn([l1, 0.0]), turn([0.0, 1.0]), l2),
        ];
        let flexibility = frame_flexibility(&members, &steel());
        for (k, load) in [[1.0e3, 0.0, 0.0], [0.0, -2.0e3, 0.0], [0.0, 0.0, 300.0]]
            .into_iter()
            .enumerate()
        {
            let force = turn([load[0], load[1]]);
            let global = [force[0], force[1], load[2]];
            let x = solve(&mut fem, &[(tip, global)]);
            let d = displacement(&fem, tip, &x);
            let expected: Vec<f64> = (0..3)
                .map(|i| (0..3).map(|j| flexibility[i][j] * global[j]).sum())
                .collect();
            let scale = expected.iter().fold(0.0f64, |m, e| m.max(e.abs()));
            for i in 0..3 {
                assert_close(
                    d[i],
                    expected[i],
                    scale,
                    &format!("angle {angle}, load {k}, dof {i}"),
                );
            }
            // The corner turns as one: both beams' corner nodes share the rotation dof.
            assert_eq!(
                fem.node_dofs(corner[0]).rotation,
                fem.node_dofs(corner[1]).rotation
            );
        }
    }
}

/// A weld between two collinear beams is one beam of the same length and element count.
#[test]
fn weld_of_collinear_beams_equals_one_beam() {
    let length = 1.4;
    let load = [(0.0, 1.0), (0.3, -0.8)];
    let direction = [0.6, 0.8];
    let mut one = Mesh::default();
    let body = one.add_body("bar");
    let whole = one.add_beam(beam(body, [0.1, 0.2], direction, length, 4));
    let root = one.start(whole);
    clamp(&mut one, root);
    let mut two = Mesh::default();
    let body = two.add_body("bar");
    let first = two.add_beam(beam(body, [0.1, 0.2], direction, 0.5 * length, 2));
    let middle = [
        0.1 + 0.5 * length * direction[0],
        0.2 + 0.5 * length * direction[1],
    ];
    let second = two.add_beam(beam(body, middle, direction, 0.5 * length, 2));
    let weld = [two.end(first), two.start(second)];
    two.add_joint("weld", JointKind::Weld, &weld);
    let root = two.start(first);
    clamp(&mut two, root);
    let mut fem_one = model(&one, 0.7);
    let mut fem_two = model(&two, 0.7);
    assert_eq!(fem_one.free_dofs(), fem_two.free_dofs());
    for (fx, fy) in load {
        let tip_one = one.end(whole);
        let tip_two = two.end(second);
        let x1 = solve(&mut fem_one, &[(tip_one, [1e3 * fx, 1e3 * fy, 50.0])]);
        let x2 = solve(&mut fem_two, &[(tip_two, [1e3 * fx, 1e3 * fy, 50.0])]);
        let pairs = [
            (tip_one, tip_two),
            (NodeRef { beam: 0, node: 4 }, weld[0]),
            (NodeRef { beam: 0, node: 4 }, weld[1]),
            (NodeRef { beam: 0, node: 2 }, NodeRef { beam: 0, node: 2 }),
            (NodeRef { beam: 0, node: 7 }, NodeRef { beam: 1, node: 3 }),
        ];
        for (a, b) in pairs {
            let (d1, d2) = (
                displacement(&fem_one, a, &x1),
                displacement(&fem_two, b, &x2),
            );
            let scale = d1.iter().fold(0.0f64, |m, e| m.max(e.abs()));
            for i in 0..3 {
                assert!(
                    (d1[i] - d2[i]).abs() <= 1e-12 * scale,
                    "{a:?} vs {b:?} dof {i}: {} vs {}",
                    d1[i],
                    d2[i]
                );
            }
        }
        let probe_one = fem_one.probe(0, 0.375, &x1);
        let probe_two = fem_two.probe(0, 0.75, &x2);
        assert!((probe_one.bending_moment - probe_two.bending_moment).abs() < 1e-9 * 1e3);
    }
}

/// A cantilever whose tip sits on a ground guide at 30 degrees: the tip moves only along the
/// guide, by the along-guide compliance of the cantilever; the guide takes the load across
/// it, and a load along it leaves a reaction across it from the cantilever's anisotropy.
#[test]
fn ground_guide_at_30_degrees_lets_the_node_move_only_along_it() {
    let length = 0.8;
    let gamma = 30f64.to_radians();
    let g = [gamma.cos(), gamma.sin()];
    let n = [-g[1], g[0]];
    let mut mesh = Mesh::default();
    let body = mesh.add_body("bar");
    let bar = mesh.add_beam(beam(body, [0.0, 0.0], [1.0, 0.0], length, 3));
    let root = mesh.start(bar);
    clamp(&mut mesh, root);
    let tip = mesh.end(bar);
    mesh.add_joint(
        "slider",
        JointKind::GroundGuide {
            direction: [2.0 * g[0], 2.0 * g[1]],
        },
        &[tip],
    );
    let mut fem = model(&mesh, 0.0);
    let across = fem.node_dofs(tip).translations[1];
    assert!(across >= fem.free_dofs(), "the across dof is constrained");
    // Cantilever tip stiffness with a free tip rotation: K_t = C^-1, C = diag(L/EA, L^3/(3EI)
    // + L/kGA) in the beam's frame (x = global X here).
    let p = steel();
    let compliance = [
        length / p.axial_stiffness,
        length.powi(3) / (3.0 * p.bending_stiffness) + length / p.shear_stiffness,
    ];
    let k_t = |v: [f64; 2]| [v[0] / compliance[0], v[1] / compliance[1]];
    let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
    let zero = vec![0.0; fem.free_dofs()];
    for (along, across_load) in [(0.0, 5.0e3), (4.0e3, 0.0), (-3.0e3, 2.0e3)] {
        let force = [
            along * g[0] + across_load * n[0],
            along * g[1] + across_load * n[1],
        ];
        // The load enters the right-hand side through P; the reaction is K x - P at the
        // constrained dof, so P's across part is the one the guide holds.
        let x = solve(&mut fem, &[(tip, [force[0], force[1], 0.0])]);
        let d = displacement(&fem, tip, &x);
        let a = along / dot(g, k_t(g));
        // What the load would move the free tip by [m].
        let scale = (along.abs() + across_load.abs()) * compliance[1];
        assert_close(d[0], a * g[0], scale, "u along the guide");
        assert_close(d[1], a * g[1], scale, "v along the guide");
        assert!(dot([d[0], d[1]], n).abs() <= 1e-12 * scale, "moved across");
        // Reaction across: the beam's force on the node across the guide minus the load's
        // component there (R = K x - P at the constrained dof).
        let beam_force = fem.constrained_reaction(across, &x, &zero, &zero);
        let expected = dot(n, k_t([a * g[0], a * g[1]]));
        assert_close(
            beam_force,
            expected,
            along.abs().max(1.0),
            "beam force across",
        );
        let reaction = beam_force - across_load;
        if along == 0.0 {
            assert_close(
                reaction,
                -across_load,
                across_load,
                "reaction of a load across",
            );
        }
    }
}

/// A pin between two beams transmits no moment: a cantilever pinned at its tip to a link
/// whose far end is a ground pivot, loaded across at the pin. The link (a two-force member
/// along the load's normal) carries nothing across, so the cantilever deflects as if free, no
/// moment crosses the pin and the two beams turn apart there.
#[test]
fn revolute_joint_between_beams_transmits_no_moment() {
    let length = 0.5;
    let mut mesh = Mesh::default();
    let a_body = mesh.add_body("cantilever");
    let b_body = mesh.add_body("link");
    let a = mesh.add_beam(beam(a_body, [0.0, 0.0], [1.0, 0.0], length, 2));
    let b = mesh.add_beam(beam(b_body, [length, 0.0], [1.0, 0.0], length, 2));
    let root = mesh.start(a);
    clamp(&mut mesh, root);
    let pin = [mesh.end(a), mesh.start(b)];
    mesh.add_joint("pin", JointKind::Revolute, &pin);
    let far = mesh.end(b);
    mesh.add_joint("pivot", JointKind::GroundPivot, &[far]);
    let mut fem = model(&mesh, 0.0);
    let force = 2.0e3;
    let x = solve(&mut fem, &[(pin[0], [0.0, force, 0.0])]);
    let p = steel();
    let free_tip =
        force * length.powi(3) / (3.0 * p.bending_stiffness) + force * length / p.shear_stiffness;
    let d = displacement(&fem, pin[0], &x);
    assert_close(d[1], free_tip, free_tip, "cantilever tip");
    let moment_scale = force * length;
    for position in [0.0, 0.25, 0.5, 1.0] {
        let m = fem.probe(b, position, &x).bending_moment;
        assert!(
            m.abs() < 1e-8 * moment_scale,
            "link moment {m} at {position}"
        );
    }
    let tip_moment = fem.probe(a, 1.0, &x).bending_moment;
    assert!(
        tip_moment.abs() < 1e-8 * moment_scale,
        "moment at the pin {tip_moment}"
    );
    let root_moment = fem.probe(a, 0.0, &x).bending_moment;
    assert_close(root_moment.abs(), moment_scale, moment_scale, "root moment");
    let (ra, rb) = (
        fem.node_dofs(pin[0]).rotation,
        fem.node_dofs(pin[1]).rotation,
    );
    assert_ne!(ra, rb);
    assert!((x[ra] - x[rb]).abs() > 1e-3 * free_tip / length);
    // Welded instead, the link bends and a moment crosses the joint.
    mesh.joints[1].kind = JointKind::Weld;
    mesh.bodies.truncate(1);
    mesh.beams[b].body = a_body;
    let mut welded = model(&mesh, 0.0);
    let x = solve(&mut welded, &[(pin[0], [0.0, force, 0.0])]);
    assert!(welded.probe(b, 0.0, &x).bending_moment.abs() > 0.1 * moment_scale);
}

/// Rules that cannot hold are refused with the field and the value named.
#[test]
fn invalid_rules_are_refused() {
    let mut mesh = Mesh::default();
    let one = mesh.add_body("one");
    let two = mesh.add_body("two");
    let a = mesh.add_beam(beam(one, [0.0, 0.0], [1.0, 0.0], 1.0, 1));
    let b = mesh.add_beam(beam(two, [1.0, 0.0], [1.0, 0.0], 1.0, 1));
    let mut bad = mesh.clone();
    bad.add_joint("w", JointKind::Weld, &[bad.end(a), bad.start(b)]);
    let e = ElasticLinkage::new(&bad, FemOptions::default()).unwrap_err();
    assert!(e.to_string().contains("joints[w].nodes[1].beam = 1"), "{e}");
    let mut bad = mesh.clone();
    bad.add_joint("r", JointKind::Revolute, &[NodeRef { beam: 0, node: 3 }]);
    let e = ElasticLinkage::new(&bad, FemOptions::default()).unwrap_err();
    assert!(e.to_string().contains("joints[r].nodes[0].node = 3"), "{e}");
    let mut bad = mesh.clone();
    bad.add_joint(
        "g",
        JointKind::GroundGuide {
            direction: [0.0, 0.0],
        },
        &[bad.end(a)],
    );
    let e = ElasticLinkage::new(&bad, FemOptions::default()).unwrap_err();
    assert!(e.to_string().contains("guide direction"), "{e}");
    let mut bad = mesh.clone();
    bad.beams[1].length = -1.0;
    let e = ElasticLinkage::new(&bad, FemOptions::default()).unwrap_err();
    assert!(e.to_string().contains(".length = -1"), "{e}");
    let mut bad = mesh;
    bad.prescribe_rotation("p", NodeRef { beam: 0, node: 0 });
    bad.prescribe_rotation("q", NodeRef { beam: 0, node: 0 });
    let e = ElasticLinkage::new(&bad, FemOptions::default()).unwrap_err();
    assert!(e.to_string().contains("already prescribed"), "{e}");
}

/// A guide node's dofs are the global ones turned to the guide: under rigid motion the
/// rigid velocities, the rigid kinetic energy and the load P - M d2(R0) of a guided mesh are
/// those of the same mesh without the guide, projected on (along, across).
#[test]
fn guide_basis_turns_rigid_motion_mass_and_load() {
    let gamma = 30f64.to_radians();
    let (g, n) = ([gamma.cos(), gamma.sin()], [-gamma.sin(), gamma.cos()]);
    let mut free = Mesh {
        gravity: [0.3, -9.81],
        ..Mesh::default()
    };
    let crank = free.add_body("crank");
    let arm = free.add_body("arm");
    let a = free.add_beam(beam(crank, [0.0, 0.0], [1.0, 0.0], 0.3, 1));
    let b = free.add_beam(beam(arm, [0.05, 0.02], [0.8, -0.6], 0.9, 2));
    let pin = [free.end(a), free.start(b)];
    free.add_joint("pin", JointKind::Revolute, &pin);
    let root = free.start(a);
    free.add_joint("pivot", JointKind::GroundPivot, &[root]);
    free.inertias.push(NodeInertia {
        name: "slider".into(),
        node: free.end(b),
        inertia: 0.0,
        mass: 1.5,
    });
    let mut guided = free.clone();
    let slider = guided.end(b);
    guided.add_joint("guide", JointKind::GroundGuide { direction: g }, &[slider]);
    let motions = [
        LinkMotion {
            angle: 0.7,
            angular_velocity: 60.0,
            angular_acceleration: -300.0,
            ..Default::default()
        },
        LinkMotion {
            origin: [0.2, 0.25],
            origin_velocity: [-14.0, 11.0],
            origin_acceleration: [-900.0, -500.0],
            angle: -0.2,
            angular_velocity: -12.0,
            angular_acceleration: 400.0,
        },
    ];
    let mut f = ElasticLinkage::new(&free, FemOptions::default()).unwrap();
    let mut h = ElasticLinkage::new(&guided, FemOptions::default()).unwrap();
    f.set_configuration(&motions).unwrap();
    h.set_configuration(&motions).unwrap();
    assert_eq!(h.free_dofs(), f.free_dofs() - 1);
    let (mut qf, mut qh) = (vec![0.0; f.total_dofs()], vec![0.0; h.total_dofs()]);
    f.rigid_velocities(&motions, &mut qf);
    h.rigid_velocities(&motions, &mut qh);
    let rigid_f = f.kinetic_energy(&vec![0.0; f.free_dofs()]);
    let rigid_h = h.kinetic_energy(&vec![0.0; h.free_dofs()]);
    assert!(
        (rigid_f - rigid_h).abs() < 1e-12 * rigid_f,
        "{rigid_f} vs {rigid_h}"
    );
    for beam in [a, b] {
        for node in 0..free.beams[beam].node_count() {
            let r = NodeRef { beam, node };
            let (df, dh) = (f.node_dofs(r), h.node_dofs(r));
            let pairs: Vec<(f64, f64, f64, f64)> =
                [(&qf, &qh), (&f.load_all().to_vec(), &h.load_all().to_vec())]
                    .into_iter()
                    .map(|(vf, vh)| {
                        (
                            vf[df.translations[0]],
                            vf[df.translations[1]],
                            vh[dh.translations[0]],
                            vh[dh.translations[1]],
                        )
                    })
                    .collect();
            for (k, &(x, y, first, second)) in pairs.iter().enumerate() {
                let (along, across) = match dh.basis {
                    Some(_) => (g[0] * x + g[1] * y, n[0] * x + n[1] * y),
                    None => (x, y),
                };
                let scale = x.abs().max(y.abs()).max(1.0);
                assert!(
                    (first - along).abs() < 1e-12 * scale,
                    "{r:?} quantity {k}: {first} vs {along}"
                );
                assert!(
                    (second - across).abs() < 1e-12 * scale,
                    "{r:?} quantity {k}: {second} vs {across}"
                );
            }
            assert_eq!(dh.basis.is_some(), r == slider);
        }
    }
}

/// Point loads enter P consistently: at an inner node of a cantilever the tip deflects as
/// Timoshenko beam theory says, a tip moment turns the tip by M L / EI, a load on a guide node
/// is taken across by the guide's reaction, and `set_point_load` changes P at once.
#[test]
fn point_loads_match_beam_theory_and_load_the_guide() {
    let (length, force, moment) = (0.8, -1.5e3, 120.0);
    let mut mesh = Mesh::default();
    let body = mesh.add_body("bar");
    let bar = mesh.add_beam(beam(body, [0.0, 0.0], [1.0, 0.0], length, 2));
    let root = mesh.start(bar);
    clamp(&mut mesh, root);
    for (position, f, m) in [(0.25, [0.0, force], 0.0), (1.0, [0.0, 0.0], moment)] {
        mesh.loads.push(PointLoad {
            name: format!("at {position}"),
            beam: bar,
            position,
            force: f,
            moment: m,
        });
    }
    let mut fem = model(&mesh, 0.0);
    let mut x = vec![0.0; fem.free_dofs()];
    fem.kineto_static(&mut x).unwrap();
    let p = steel();
    let a = 0.25 * length;
    let ei = p.bending_stiffness;
    let deflection = force * a.powi(3) / (3.0 * ei)
        + force * a * a * (length - a) / (2.0 * ei)
        + force * a / p.shear_stiffness
        + moment * length * length / (2.0 * ei);
    let rotation = force * a * a / (2.0 * ei) + moment * length / ei;
    let tip = displacement(&fem, mesh.end(bar), &x);
    assert_close(tip[1], deflection, deflection.abs(), "tip deflection");
    assert_close(tip[2], rotation, rotation.abs(), "tip rotation");
    // Halving the loads halves the response.
    fem.set_point_load(0, [0.0, 0.5 * force], 0.0);
    fem.set_point_load(1, [0.0, 0.0], 0.5 * moment);
    let mut half = vec![0.0; fem.free_dofs()];
    fem.kineto_static(&mut half).unwrap();
    let tip_half = displacement(&fem, mesh.end(bar), &half);
    assert_close(
        tip_half[1],
        0.5 * deflection,
        deflection.abs(),
        "half the loads",
    );
    // Their power on the bar turning rigidly at omega about its root: F . (omega a e_y) for
    // the force at a, M omega for the moment.
    let omega = 10.0;
    let turning = [LinkMotion {
        angular_velocity: omega,
        ..Default::default()
    }];
    fem.set_configuration(&turning).unwrap();
    let power = fem.gravity_power(&vec![0.0; fem.free_dofs()]);
    let expected = 0.5 * force * omega * a + 0.5 * moment * omega;
    assert_close(power, expected, expected.abs(), "power of the point loads");
    // The same bar with its tip on a guide at 30 degrees and the load at the tip: the guide's
    // reaction R = K x - P at the across dof takes the load's component across.
    let gamma = 30f64.to_radians();
    let (g, n) = ([gamma.cos(), gamma.sin()], [-gamma.sin(), gamma.cos()]);
    let tip = mesh.end(bar);
    mesh.add_joint("slider", JointKind::GroundGuide { direction: g }, &[tip]);
    let across_load = 4.0e3;
    mesh.loads = vec![PointLoad {
        name: "push".into(),
        beam: bar,
        position: 1.0,
        force: [across_load * n[0], across_load * n[1]],
        moment: 0.0,
    }];
    let mut guided = model(&mesh, 0.0);
    let mut x = vec![0.0; guided.free_dofs()];
    guided.kineto_static(&mut x).unwrap();
    let zero = vec![0.0; guided.free_dofs()];
    let across = guided.node_dofs(tip).translations[1];
    let reaction = guided.constrained_reaction(across, &x, &zero, &zero);
    assert_close(reaction, -across_load, across_load, "guide reaction");
    assert!(
        x.iter().all(|v| v.abs() < 1e-15),
        "a load across the guide moves nothing"
    );
}
