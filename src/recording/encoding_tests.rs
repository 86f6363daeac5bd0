//! The encoders `build.rs` writes for the plain records give prost's bytes.

use crate::{pb, records};
use prost::Message;

/// Values that take every branch: zero (left out), minus zero (left out, as prost
/// does), NaN and infinities (kept), tiny and huge magnitudes.
fn value(i: usize, k: usize) -> f64 {
    const V: [f64; 9] = [
        0.0,
        -0.0,
        1.0,
        -2.5e-300,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        6.02e23,
        -1.0 / 3.0,
    ];
    V[(i * 7 + k * 3) % V.len()]
}

/// Integers across the varint lengths.
const INTS: [u64; 6] = [0, 1, 127, 128, 300, u32::MAX as u64];

/// Case `i` of message `name`: every field set through the schema (reflection),
/// then decoded by prost into its generated type.
fn case<P: Message + Default>(name: &str, i: usize) -> P {
    use prost_reflect::{DescriptorPool, DynamicMessage, Kind, Value};
    let pool = DescriptorPool::decode(crate::DESCRIPTOR_SET).unwrap();
    let desc = pool.get_message_by_name(name).unwrap();
    let mut m = DynamicMessage::new(desc.clone());
    for (k, f) in desc.fields().enumerate() {
        let v = match f.kind() {
            Kind::Double => Value::F64(value(i, k)),
            Kind::Uint32 => Value::U32(INTS[(i + k) % 6] as u32),
            Kind::Uint64 => Value::U64(INTS[(i + k) % 6] << ((i % 3) * 20)),
            other => panic!("{name}.{}: {other:?} is not a plain record field", f.name()),
        };
        m.set_field(&f, v);
    }
    P::decode(m.encode_to_vec().as_slice()).unwrap()
}

macro_rules! same_bytes {
    ($name:literal, $plain:ty, $pb:ty) => {{
        for i in 0..40 {
            let p: $pb = case($name, i);
            let mut ours = vec![];
            <$plain>::from(&p).encode_protobuf(&mut ours);
            assert_eq!(ours, p.encode_to_vec(), "{} case {i}", $name);
        }
    }};
}

#[test]
fn the_generated_encoders_write_what_prost_writes() {
    same_bytes!("chutesim.v1.State", records::State, pb::State);
    same_bytes!("chutesim.v1.Forces", records::Forces, pb::Forces);
    same_bytes!(
        "chutesim.v1.Coefficients",
        records::Coefficients,
        pb::Coefficients
    );
    same_bytes!("chutesim.v1.Geometry", records::Geometry, pb::Geometry);
    same_bytes!("chutesim.v1.Derived", records::Derived, pb::Derived);
    same_bytes!(
        "chutesim.v1.Diagnostics",
        records::Diagnostics,
        pb::Diagnostics
    );
}
