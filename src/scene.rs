//! The 3D view of the system (forebody, suspension lines, canopy as a surface of
//! revolution of frustum and crown, reefing ring) as Foxglove scene entities
//! (`encode.rs`, straight into a recording's chunk), and the
//! same geometry as plain meshes for other viewers.
//!
//! Frame `chutesim`: x along the flight path (forward), y and z across it, origin on the
//! forebody, so the view follows the system.

use crate::model::Outputs;
use crate::params::Params;
use std::f64::consts::PI;

mod encode;
pub use encode::encode_scene_update;

/// What the scene needs to know about the article (fixed for a run).
#[derive(Debug, Clone, PartialEq)]
pub struct SceneSpec {
    pub lines: usize,
    pub reefed_stages: usize,
    pub vent_radius_m: f64,
    pub crown_eccentricity: f64,
    pub nominal_radius_m: f64,
    /// Unstretched length of riser, lines and canopy, forebody to vent (the view's
    /// extent).
    pub length_m: f64,
}

impl SceneSpec {
    /// Takes the geometry constants from the run's parameters.
    pub fn new(p: &Params) -> SceneSpec {
        SceneSpec {
            lines: p.lines.count as usize,
            reefed_stages: p.stages.len(),
            vent_radius_m: p.vent_radius_m,
            crown_eccentricity: p.crown_eccentricity,
            nominal_radius_m: p.nominal_radius_m(),
            length_m: p.total_length_m(),
        }
    }
}

/// When a scene frame is due: the first step at or after the previous frame's time plus
/// one period (every viewer output takes its frames by this one rule, so they match).
#[derive(Debug, Clone, Copy)]
pub struct SceneClock {
    next_s: f64,
    period_s: f64,
}

impl SceneClock {
    /// Frames at `rate_hz` per second of simulated time; none at 0.
    pub fn new(rate_hz: f64) -> SceneClock {
        SceneClock {
            next_s: if rate_hz > 0.0 { 0.0 } else { f64::INFINITY },
            period_s: if rate_hz > 0.0 {
                1.0 / rate_hz
            } else {
                f64::INFINITY
            },
        }
    }

    /// Whether the step at `t` carries a frame (and if so, the clock moves on).
    pub fn due(&mut self, t: f64) -> bool {
        if t >= self.next_s {
            self.next_s = t + self.period_s;
            true
        } else {
            false
        }
    }
}

/// A triangle mesh: vertices and vertex-index triples.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

/// Number of points around the canopy (capped for the view; the model is axisymmetric).
const AROUND: usize = 32;
/// Points along the crown meridian.
const CROWN: usize = 6;

/// The cosine and sine of each of the `AROUND` angles, worked out once.
fn around() -> &'static [(f64, f64); AROUND] {
    static TABLE: std::sync::OnceLock<[(f64, f64); AROUND]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|j| {
            let a = 2.0 * PI * j as f64 / AROUND as f64;
            (a.cos(), a.sin())
        })
    })
}

/// Canopy surface of revolution: frustum from the skirt to the maximum radius, then the
/// crown (half an oblate spheroid) to the vent. `None` in phase I.
pub fn canopy_mesh(spec: &SceneSpec, o: &Outputs) -> Option<Mesh> {
    let s = &o.state;
    if s.phase != 2 {
        return None;
    }
    let x_s = s.skirt_position_m - s.forebody_position_m;
    let x_c = s.canopy_position_m - s.forebody_position_m;
    let rc = s.canopy_radius_m;
    let mut profile = vec![(x_s, s.skirt_radius_m), (x_c, rc)];
    let c = (spec.vent_radius_m / rc).clamp(0.0, 1.0);
    let psi_v = c.acos();
    for k in 1..=CROWN {
        let psi = psi_v * k as f64 / CROWN as f64;
        profile.push((
            x_c - spec.crown_eccentricity * rc * psi.sin(),
            rc * psi.cos(),
        ));
    }
    let mut m = Mesh {
        vertices: Vec::with_capacity(profile.len() * AROUND),
        triangles: Vec::with_capacity(2 * (profile.len() - 1) * AROUND),
    };
    for &(x, r) in &profile {
        for &(cos, sin) in around() {
            m.vertices.push([x, r * cos, r * sin]);
        }
    }
    for i in 0..profile.len() - 1 {
        for j in 0..AROUND {
            let a = (i * AROUND + j) as u32;
            let b = (i * AROUND + (j + 1) % AROUND) as u32;
            let c = a + AROUND as u32;
            let d = b + AROUND as u32;
            m.triangles.push([a, b, c]);
            m.triangles.push([b, d, c]);
        }
    }
    Some(m)
}

/// Segments of the suspension lines (forebody, or the riser's joint, to skirt) and the
/// riser (forebody to joint, with one) or, in phase I, of the deployed column (forebody
/// to bag).
pub fn line_segments(spec: &SceneSpec, o: &Outputs) -> Vec<[[f64; 3]; 2]> {
    let s = &o.state;
    if s.phase != 2 {
        return vec![[
            [0.0; 3],
            [s.bag_position_m - s.forebody_position_m, 0.0, 0.0],
        ]];
    }
    let x_s = s.skirt_position_m - s.forebody_position_m;
    // The riser runs along the axis (0 long without one).
    let joint = [-o.geom.riser_length_m, 0.0, 0.0];
    let riser = (o.geom.riser_length_m > 0.0).then_some([[0.0; 3], joint]);
    riser
        .into_iter()
        .chain((0..spec.lines).map(|i| {
            let a = 2.0 * PI * i as f64 / spec.lines as f64;
            [
                joint,
                [x_s, s.skirt_radius_m * a.cos(), s.skirt_radius_m * a.sin()],
            ]
        }))
        .collect()
}

/// The reefing ring at the skirt while a reefing line is in force.
pub fn reefing_ring(spec: &SceneSpec, o: &Outputs) -> Option<Vec<[f64; 3]>> {
    let s = &o.state;
    if s.phase != 2 || s.reef_stage as usize > spec.reefed_stages {
        return None;
    }
    let x_s = s.skirt_position_m - s.forebody_position_m;
    Some(
        around()
            .iter()
            .map(|&(cos, sin)| [x_s, s.skirt_radius_m * cos, s.skirt_radius_m * sin])
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::foxglove as fg;

    // The scene as prost's message struct, built field by field: the reference the
    // direct encoder (`encode.rs`) is checked against.

    fn p3(v: [f64; 3]) -> fg::Point3 {
        fg::Point3 {
            x: v[0],
            y: v[1],
            z: v[2],
        }
    }

    fn color(r: f64, g: f64, b: f64, a: f64) -> Option<fg::Color> {
        Some(fg::Color { r, g, b, a })
    }

    fn identity() -> Option<fg::Pose> {
        Some(fg::Pose {
            position: Some(fg::Vector3 {
                x: 0.0,
                y: 0.0,
                z: 0.0,
            }),
            orientation: Some(fg::Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            }),
        })
    }

    /// One Foxglove scene update for a recorded step: every entity replaces the previous one
    /// with the same id.
    fn scene_update(
        spec: &SceneSpec,
        o: &Outputs,
        stamp: prost_types::Timestamp,
    ) -> fg::SceneUpdate {
        let entity = |id: &str| fg::SceneEntity {
            timestamp: Some(stamp),
            frame_id: "chutesim".into(),
            id: id.into(),
            ..Default::default()
        };
        let r0 = spec.nominal_radius_m;
        let mut forebody = entity("forebody");
        // A store-like cylinder along x, scaled to the canopy for visibility.
        forebody.cylinders.push(fg::CylinderPrimitive {
            pose: Some(fg::Pose {
                position: Some(fg::Vector3 {
                    x: 0.15 * r0,
                    y: 0.0,
                    z: 0.0,
                }),
                // Cylinders are along z: turn z onto x.
                orientation: Some(fg::Quaternion {
                    x: 0.0,
                    y: (0.5f64).sqrt(),
                    z: 0.0,
                    w: (0.5f64).sqrt(),
                }),
            }),
            size: Some(fg::Vector3 {
                x: 0.08 * r0,
                y: 0.08 * r0,
                z: 0.3 * r0,
            }),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: color(0.25, 0.45, 0.85, 1.0),
        });
        let mut lines = entity("lines");
        let segs = line_segments(spec, o);
        lines.lines.push(fg::LinePrimitive {
            r#type: fg::line_primitive::Type::LineList as i32,
            pose: identity(),
            thickness: 1.0,
            scale_invariant: true,
            points: segs.iter().flat_map(|s| [p3(s[0]), p3(s[1])]).collect(),
            color: color(0.7, 0.7, 0.7, 1.0),
            ..Default::default()
        });
        let mut entities = vec![forebody, lines];
        if o.state.phase == 1 {
            let mut bag = entity("bag");
            let d = 0.06 * r0;
            bag.spheres.push(fg::SpherePrimitive {
                pose: Some(fg::Pose {
                    position: Some(fg::Vector3 {
                        x: o.state.bag_position_m - o.state.forebody_position_m,
                        y: 0.0,
                        z: 0.0,
                    }),
                    orientation: Some(fg::Quaternion {
                        x: 0.0,
                        y: 0.0,
                        z: 0.0,
                        w: 1.0,
                    }),
                }),
                size: Some(fg::Vector3 { x: d, y: d, z: d }),
                color: color(0.9, 0.6, 0.1, 1.0),
            });
            entities.push(bag);
        }
        let mut canopy = entity("canopy");
        if let Some(m) = canopy_mesh(spec, o) {
            canopy.triangles.push(fg::TriangleListPrimitive {
                pose: identity(),
                points: m.vertices.iter().map(|v| p3(*v)).collect(),
                color: color(0.95, 0.45, 0.1, 0.85),
                indices: m.triangles.iter().flatten().copied().collect(),
                ..Default::default()
            });
        }
        entities.push(canopy);
        let mut ring = entity("reefing_ring");
        if let Some(pts) = reefing_ring(spec, o) {
            ring.lines.push(fg::LinePrimitive {
                r#type: fg::line_primitive::Type::LineLoop as i32,
                pose: identity(),
                thickness: 3.0,
                scale_invariant: true,
                points: pts.into_iter().map(p3).collect(),
                color: color(0.85, 0.1, 0.1, 1.0),
                ..Default::default()
            });
        }
        entities.push(ring);
        fg::SceneUpdate {
            deletions: vec![],
            entities,
        }
    }

    fn spec() -> SceneSpec {
        SceneSpec {
            lines: 8,
            reefed_stages: 1,
            vent_radius_m: 0.2,
            crown_eccentricity: 0.6,
            nominal_radius_m: 3.0,
            length_m: 10.0,
        }
    }

    #[test]
    fn canopy_mesh_is_a_closed_band_of_revolution_with_the_right_radii() {
        let mut o = Outputs::default();
        o.state.phase = 2;
        o.state.reef_stage = 1;
        o.state.forebody_position_m = 10.0;
        o.state.skirt_position_m = 3.0;
        o.state.skirt_radius_m = 0.5;
        o.state.canopy_position_m = 2.0;
        o.state.canopy_radius_m = 1.5;
        let m = canopy_mesh(&spec(), &o).unwrap();
        let rings = m.vertices.len() / AROUND;
        assert_eq!(rings, 2 + CROWN);
        assert_eq!(m.triangles.len(), 2 * AROUND * (rings - 1));
        let r = |v: &[f64; 3]| v[1].hypot(v[2]);
        assert!((r(&m.vertices[0]) - 0.5).abs() < 1e-12 && (m.vertices[0][0] + 7.0).abs() < 1e-12);
        assert!((r(&m.vertices[AROUND]) - 1.5).abs() < 1e-12);
        // The last ring is the vent.
        assert!((r(m.vertices.last().unwrap()) - 0.2).abs() < 1e-9);
        assert!(m
            .triangles
            .iter()
            .flatten()
            .all(|&i| (i as usize) < m.vertices.len()));
        assert_eq!(line_segments(&spec(), &o).len(), 8);
        assert!(reefing_ring(&spec(), &o).is_some());
        o.state.reef_stage = 2;
        assert!(reefing_ring(&spec(), &o).is_none());
    }

    /// The hand-written encoder writes the bytes prost writes for `scene_update`'s
    /// message: in phase I, reefed, disreefed, with the zeros and signs a run gives.
    #[test]
    fn the_direct_encoding_is_prosts() {
        use prost::Message;
        let mut cases = vec![];
        let mut o = Outputs::default();
        o.state.phase = 1;
        o.state.forebody_position_m = 5.0;
        o.state.bag_position_m = -2.5;
        cases.push((o.clone(), (0, 0)));
        o.state.bag_position_m = 5.0; // the bag on the forebody: a zero offset
        cases.push((o.clone(), (0, 1)));
        o.state.phase = 2;
        o.state.reef_stage = 1;
        o.state.skirt_position_m = -3.0;
        o.state.skirt_radius_m = 0.5;
        o.state.canopy_position_m = -4.0;
        o.state.canopy_radius_m = 1.5;
        cases.push((o.clone(), (1, 999_999_999)));
        o.state.reef_stage = 2;
        o.state.skirt_radius_m = -0.0;
        cases.push((o.clone(), (3, 250_000_000)));
        o.state.skirt_radius_m = 2.0e-300;
        o.state.canopy_radius_m = 4.0;
        cases.push((o.clone(), (123_456_789_012, 7)));
        let mut big = spec();
        big.lines = 400; // a line entity over 16 kB: a three-byte length
        big.nominal_radius_m = 0.0;
        for (o, (seconds, nanos)) in cases {
            for sp in [spec(), big.clone()] {
                let stamp = prost_types::Timestamp { seconds, nanos };
                let want = scene_update(&sp, &o, stamp).encode_to_vec();
                let mut got = vec![0xAA]; // appends to what is there
                encode_scene_update(&sp, &o, (seconds, nanos), &mut got);
                assert_eq!(got[0], 0xAA);
                assert_eq!(
                    got[1..],
                    want[..],
                    "phase {} stage {}",
                    o.state.phase,
                    o.state.reef_stage
                );
            }
        }
    }
}
