//! The scene update encoded straight into a buffer: the bytes prost writes for the
//! `foxglove.SceneUpdate` of the scene's entities (a test builds that message with
//! prost and compares the bytes over every phase and stage), without building its vectors and strings first and without prost's
//! length pass at each level of nesting (prost works out a canopy vertex's length once
//! per enclosing message). Hand-written because no protobuf crate encodes a nested
//! message from borrowed geometry: each wants the message built.
//!
//! A nested message is written with a one-byte length placeholder, filled in after its
//! body; a body of 128 bytes or more is moved on by the varint's extra bytes (only the
//! entities and the large primitives: points, poses and colours are shorter).

use super::{canopy_mesh, line_segments, reefing_ring, SceneSpec};
use crate::model::Outputs;

const VARINT: u8 = 0;
const FIXED64: u8 = 1;
const LEN: u8 = 2;

/// `v` as a protobuf varint: the bytes and how many.
fn varint_bytes(mut v: u64) -> ([u8; 10], usize) {
    let (mut b, mut n) = ([0u8; 10], 0);
    while v >= 0x80 {
        b[n] = (v as u8) | 0x80;
        v >>= 7;
        n += 1;
    }
    b[n] = v as u8;
    (b, n + 1)
}

fn varint(buf: &mut Vec<u8>, v: u64) {
    let (b, n) = varint_bytes(v);
    buf.extend_from_slice(&b[..n]);
}

fn key(buf: &mut Vec<u8>, field: u32, wire: u8) {
    varint(buf, ((field as u64) << 3) | wire as u64);
}

/// A proto3 double: left out when zero (either sign), as prost does.
fn double(buf: &mut Vec<u8>, field: u32, v: f64) {
    if v != 0.0 {
        key(buf, field, FIXED64);
        buf.extend_from_slice(&v.to_le_bytes());
    }
}

fn boolean(buf: &mut Vec<u8>, field: u32, v: bool) {
    if v {
        key(buf, field, VARINT);
        buf.push(1);
    }
}

/// An int32 or enum (negative values sign-extended to ten bytes).
fn int32(buf: &mut Vec<u8>, field: u32, v: i32) {
    if v != 0 {
        key(buf, field, VARINT);
        varint(buf, v as i64 as u64);
    }
}

fn int64(buf: &mut Vec<u8>, field: u32, v: i64) {
    if v != 0 {
        key(buf, field, VARINT);
        varint(buf, v as u64);
    }
}

fn string(buf: &mut Vec<u8>, field: u32, s: &str) {
    if !s.is_empty() {
        key(buf, field, LEN);
        varint(buf, s.len() as u64);
        buf.extend_from_slice(s.as_bytes());
    }
}

/// A nested message (present even when empty, as an `Option` that is `Some`).
fn message(buf: &mut Vec<u8>, field: u32, body: impl FnOnce(&mut Vec<u8>)) {
    key(buf, field, LEN);
    let at = buf.len();
    buf.push(0);
    body(buf);
    let len = buf.len() - at - 1;
    if len < 0x80 {
        buf[at] = len as u8;
        return;
    }
    let (prefix, n) = varint_bytes(len as u64);
    buf.resize(buf.len() + n - 1, 0);
    buf.copy_within(at + 1..at + 1 + len, at + n);
    buf[at..at + n].copy_from_slice(&prefix[..n]);
}

/// `Vector3`, `Point3`: x, y, z, as one append (the scene's most frequent message: its
/// key and length are one byte each).
fn xyz(buf: &mut Vec<u8>, field: u32, v: [f64; 3]) {
    debug_assert!(field < 16);
    let mut m = [0u8; 29];
    m[0] = ((field << 3) as u8) | LEN;
    let mut n = 2;
    for (i, x) in v.into_iter().enumerate() {
        if x != 0.0 {
            m[n] = (((i as u8) + 1) << 3) | FIXED64;
            m[n + 1..n + 9].copy_from_slice(&x.to_le_bytes());
            n += 9;
        }
    }
    m[1] = (n - 2) as u8;
    buf.extend_from_slice(&m[..n]);
}

/// `Quaternion` x, y, z, w or `Color` r, g, b, a.
fn four(buf: &mut Vec<u8>, field: u32, v: [f64; 4]) {
    message(buf, field, |b| {
        for (i, x) in v.into_iter().enumerate() {
            double(b, i as u32 + 1, x);
        }
    });
}

fn pose(buf: &mut Vec<u8>, field: u32, position: [f64; 3], orientation: [f64; 4]) {
    message(buf, field, |b| {
        xyz(b, 1, position);
        four(b, 2, orientation);
    });
}

const IDENTITY: [f64; 4] = [0.0, 0.0, 0.0, 1.0];

/// `LinePrimitive` (field 11 of an entity): its points and one colour.
fn line(buf: &mut Vec<u8>, kind: i32, thickness: f64, points: &[[f64; 3]], color: [f64; 4]) {
    message(buf, 11, |b| {
        int32(b, 1, kind);
        pose(b, 2, [0.0; 3], IDENTITY);
        double(b, 3, thickness);
        boolean(b, 4, true);
        for p in points {
            xyz(b, 5, *p);
        }
        four(b, 6, color);
    });
}

/// Appends the scene update for step `o` at `stamp` (seconds, nanos) to `buf`.
pub fn encode_scene_update(spec: &SceneSpec, o: &Outputs, stamp: (i64, i32), buf: &mut Vec<u8>) {
    let s = &o.state;
    let r0 = spec.nominal_radius_m;
    // A `SceneEntity` (field 2 of the update): timestamp, frame, id, then its primitives.
    let entity = |buf: &mut Vec<u8>, id: &str, primitives: &dyn Fn(&mut Vec<u8>)| {
        message(buf, 2, |b| {
            message(b, 1, |b| {
                int64(b, 1, stamp.0);
                int32(b, 2, stamp.1);
            });
            string(b, 2, "chutesim");
            string(b, 3, id);
            primitives(b);
        });
    };
    entity(buf, "forebody", &|b| {
        // `CylinderPrimitive` (field 10), as `scene_update` describes it.
        message(b, 10, |b| {
            let h = (0.5f64).sqrt();
            pose(b, 1, [0.15 * r0, 0.0, 0.0], [0.0, h, 0.0, h]);
            xyz(b, 2, [0.08 * r0, 0.08 * r0, 0.3 * r0]);
            double(b, 3, 1.0);
            double(b, 4, 1.0);
            four(b, 5, [0.25, 0.45, 0.85, 1.0]);
        });
    });
    let segs = line_segments(spec, o);
    entity(buf, "lines", &|b| {
        line(b, 2, 1.0, segs.as_flattened(), [0.7, 0.7, 0.7, 1.0])
    });
    if s.phase == 1 {
        entity(buf, "bag", &|b| {
            // `SpherePrimitive` (field 9).
            message(b, 9, |b| {
                let d = 0.06 * r0;
                pose(
                    b,
                    1,
                    [s.bag_position_m - s.forebody_position_m, 0.0, 0.0],
                    IDENTITY,
                );
                xyz(b, 2, [d, d, d]);
                four(b, 3, [0.9, 0.6, 0.1, 1.0]);
            });
        });
    }
    let mesh = canopy_mesh(spec, o);
    entity(buf, "canopy", &|b| {
        let Some(m) = &mesh else { return };
        // `TriangleListPrimitive` (field 12): points, colour, packed fixed32 indices.
        message(b, 12, |b| {
            pose(b, 1, [0.0; 3], IDENTITY);
            for v in &m.vertices {
                xyz(b, 2, *v);
            }
            four(b, 3, [0.95, 0.45, 0.1, 0.85]);
            if !m.triangles.is_empty() {
                key(b, 5, LEN);
                varint(b, 12 * m.triangles.len() as u64);
                for i in m.triangles.iter().flatten() {
                    b.extend_from_slice(&i.to_le_bytes());
                }
            }
        });
    });
    let ring = reefing_ring(spec, o);
    entity(buf, "reefing_ring", &|b| {
        if let Some(pts) = &ring {
            line(b, 1, 3.0, pts, [0.85, 0.1, 0.1, 1.0]);
        }
    });
}
