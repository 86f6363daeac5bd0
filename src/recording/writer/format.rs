//! The MCAP records' byte layout (<https://mcap.dev/spec>): opcodes, little-endian
//! fields, length-prefixed strings and maps, and the records written in more than one
//! place.

use super::{Channel, Schema};
use std::collections::BTreeMap;

/// The file's first and last eight bytes.
pub(super) const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

pub(super) mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const ATTACHMENT: u8 = 0x09;
    pub const ATTACHMENT_INDEX: u8 = 0x0A;
    pub const STATISTICS: u8 = 0x0B;
    pub const METADATA: u8 = 0x0C;
    pub const METADATA_INDEX: u8 = 0x0D;
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    pub const DATA_END: u8 = 0x0F;
}

/// Little-endian field writers for a record body being built in a buffer.
pub(super) trait Put {
    fn u8(&mut self, v: u8);
    fn u16(&mut self, v: u16);
    fn u32(&mut self, v: u32);
    fn u64(&mut self, v: u64);
    fn string(&mut self, s: &str);
    fn map(&mut self, m: &BTreeMap<String, String>);
}

impl Put for Vec<u8> {
    fn u8(&mut self, v: u8) {
        self.push(v);
    }
    fn u16(&mut self, v: u16) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.extend_from_slice(s.as_bytes());
    }
    fn map(&mut self, m: &BTreeMap<String, String>) {
        let len: usize = m.iter().map(|(k, v)| 8 + k.len() + v.len()).sum();
        self.u32(len as u32);
        for (k, v) in m {
            self.string(k);
            self.string(v);
        }
    }
}

/// Starts a record in `buf`: the opcode and a length to be filled by `end_record`.
pub(super) fn begin_record(buf: &mut Vec<u8>, opcode: u8) -> usize {
    let at = buf.len();
    buf.push(opcode);
    buf.extend_from_slice(&[0; 8]);
    at
}

/// Fills in the length of the record begun at `at`.
pub(super) fn end_record(buf: &mut [u8], at: usize) {
    let len = (buf.len() - at - 9) as u64;
    buf[at + 1..at + 9].copy_from_slice(&len.to_le_bytes());
}

pub(super) fn put_schema(b: &mut Vec<u8>, s: &Schema) {
    let at = begin_record(b, op::SCHEMA);
    b.u16(s.id);
    b.string(&s.name);
    b.string(&s.encoding);
    b.u32(s.data.len() as u32);
    b.extend_from_slice(&s.data);
    end_record(b, at);
}

pub(super) fn put_channel(b: &mut Vec<u8>, c: &Channel) {
    let at = begin_record(b, op::CHANNEL);
    b.u16(c.id);
    b.u16(c.schema_id);
    b.string(&c.topic);
    b.string(&c.encoding);
    b.map(&BTreeMap::new());
    end_record(b, at);
}
