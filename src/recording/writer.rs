//! An MCAP writer for the recording's shape: a few channels known up front, many small
//! messages, chunks closed often (every flush), each chunk compressed in one call.
//!
//! Hand-written rather than the `mcap` crate's `Writer` (which the readers still use):
//! that writer hands every record field to the chunk's compression stream as it goes -
//! several stream calls per message, about 360 000 for a 23-ft run - and has no way to
//! compress a whole chunk at once; measured, it made a recorded run 3.7x the unrecorded
//! one (`docs/recording.md`). Here each message is encoded straight into the open chunk's
//! buffer, and the chunk is compressed in one call when it closes. The records are those
//! of the MCAP specification (<https://mcap.dev/spec>), version 0: header, schemas and
//! channels at the start of the data section, chunks each followed by their message
//! indexes, metadata and attachments between chunks, then the data end and a summary
//! (schemas, channels, statistics, metadata, attachment and chunk indexes, summary
//! offsets) with every CRC the format defines computed. Tests read its files with the
//! `mcap` crate's readers, linear and indexed, and the interop checks with Python's.

use std::collections::BTreeMap;
use std::io::{self, Write};

/// The file's first and last eight bytes.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

mod op {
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

/// How chunks are compressed (the MCAP names: "zstd", "lz4" frames, "" none).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChunkCompression {
    /// Zstandard at this level (negative levels are zstd's fast levels).
    Zstd(i32),
    /// LZ4 frame at this level (0 = the default, fastest).
    Lz4(u32),
    None,
}

impl ChunkCompression {
    fn name(self) -> &'static str {
        match self {
            ChunkCompression::Zstd(_) => "zstd",
            ChunkCompression::Lz4(_) => "lz4",
            ChunkCompression::None => "",
        }
    }
}

/// Little-endian field writers for a record body being built in a buffer.
trait Put {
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
fn begin_record(buf: &mut Vec<u8>, opcode: u8) -> usize {
    let at = buf.len();
    buf.push(opcode);
    buf.extend_from_slice(&[0; 8]);
    at
}

/// Fills in the length of the record begun at `at`.
fn end_record(buf: &mut [u8], at: usize) {
    let len = (buf.len() - at - 9) as u64;
    buf[at + 1..at + 9].copy_from_slice(&len.to_le_bytes());
}

struct Channel {
    id: u16,
    schema_id: u16,
    topic: String,
    encoding: String,
}

struct Schema {
    id: u16,
    name: String,
    encoding: String,
    data: Vec<u8>,
}

#[derive(Default)]
struct ChunkIndex {
    start_ns: u64,
    end_ns: u64,
    offset: u64,
    length: u64,
    message_index_offsets: Vec<(u16, u64)>,
    message_index_length: u64,
    compression: &'static str,
    compressed_size: u64,
    uncompressed_size: u64,
}

struct Index {
    offset: u64,
    length: u64,
    name: String,
    /// Attachments only: log time, create time, data size, media type.
    attachment: Option<(u64, u64, u64, String)>,
}

/// The output with its position and the data section's CRC.
struct Sink<W: Write> {
    out: W,
    /// Bytes written so far (the next record's offset).
    pos: u64,
    /// CRC of the data section so far (for the data end record).
    crc: crc32fast::Hasher,
}

impl<W: Write> Sink<W> {
    /// Writes bytes of the data section.
    fn emit(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.out.write_all(bytes)?;
        self.crc.update(bytes);
        self.pos += bytes.len() as u64;
        Ok(())
    }
}

/// Writes one MCAP file to `W` (appending only: no seeks, so a pipe would do).
pub struct Writer<W: Write> {
    sink: Sink<W>,
    compression: ChunkCompression,
    chunk_size: usize,
    zstd: Option<zstd::bulk::Compressor<'static>>,
    /// The open chunk's records, uncompressed.
    chunk: Vec<u8>,
    chunk_bounds: Option<(u64, u64)>,
    /// The open chunk's message index entries (log time, offset in the chunk), indexed
    /// by channel id.
    chunk_index: Vec<Vec<(u64, u64)>>,
    compressed: Vec<u8>,
    scratch: Vec<u8>,
    schemas: Vec<Schema>,
    channels: Vec<Channel>,
    chunks: Vec<ChunkIndex>,
    metadata: Vec<Index>,
    attachments: Vec<Index>,
    message_count: u64,
    message_bounds: Option<(u64, u64)>,
    /// Messages per channel, indexed by channel id.
    channel_counts: Vec<u64>,
}

impl<W: Write> Writer<W> {
    /// Writes the magic and the header record.
    pub fn new(
        out: W,
        profile: &str,
        library: &str,
        compression: ChunkCompression,
        chunk_size: usize,
    ) -> io::Result<Writer<W>> {
        let zstd = match compression {
            ChunkCompression::Zstd(level) => Some(zstd::bulk::Compressor::new(level)?),
            _ => None,
        };
        let mut w = Writer {
            sink: Sink {
                out,
                pos: 0,
                crc: crc32fast::Hasher::new(),
            },
            compression,
            chunk_size: chunk_size.max(1),
            zstd,
            chunk: Vec::with_capacity(chunk_size + (64 << 10)),
            chunk_bounds: None,
            chunk_index: Vec::new(),
            compressed: Vec::new(),
            scratch: Vec::with_capacity(4096),
            schemas: Vec::new(),
            channels: Vec::new(),
            chunks: Vec::new(),
            metadata: Vec::new(),
            attachments: Vec::new(),
            message_count: 0,
            message_bounds: None,
            channel_counts: Vec::new(),
        };
        w.sink.emit(MAGIC)?;
        let at = begin_record(&mut w.scratch, op::HEADER);
        w.scratch.string(profile);
        w.scratch.string(library);
        end_record(&mut w.scratch, at);
        w.emit_scratch()?;
        Ok(w)
    }

    /// Writes the record built in `scratch` (outside any chunk) and returns its offset
    /// and length.
    fn emit_scratch(&mut self) -> io::Result<(u64, u64)> {
        let at = self.sink.pos;
        self.sink.emit(&self.scratch)?;
        Ok((at, self.scratch.len() as u64))
    }

    /// Adds a schema (ids from 1) and writes its record.
    pub fn add_schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> io::Result<u16> {
        let id = self.schemas.len() as u16 + 1;
        self.schemas.push(Schema {
            id,
            name: name.into(),
            encoding: encoding.into(),
            data: data.to_vec(),
        });
        self.close_chunk()?;
        self.scratch.clear();
        put_schema(&mut self.scratch, self.schemas.last().expect("just pushed"));
        self.emit_scratch()?;
        Ok(id)
    }

    /// Adds a channel (ids from 1) and writes its record.
    pub fn add_channel(&mut self, schema_id: u16, topic: &str, encoding: &str) -> io::Result<u16> {
        let id = self.channels.len() as u16 + 1;
        self.channels.push(Channel {
            id,
            schema_id,
            topic: topic.into(),
            encoding: encoding.into(),
        });
        self.close_chunk()?;
        self.scratch.clear();
        put_channel(
            &mut self.scratch,
            self.channels.last().expect("just pushed"),
        );
        self.emit_scratch()?;
        Ok(id)
    }

    /// Writes one message into the open chunk: `encode` appends the message's data to
    /// the buffer it is given. The chunk is written out when it reaches its size.
    pub fn message(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time: u64,
        publish_time: u64,
        encode: impl FnOnce(&mut Vec<u8>),
    ) -> io::Result<()> {
        // The record's opcode, length (filled in below) and header in one copy.
        let c = &mut self.chunk;
        let at = c.len();
        let mut head = [0u8; 31];
        head[0] = op::MESSAGE;
        head[9..11].copy_from_slice(&channel_id.to_le_bytes());
        head[11..15].copy_from_slice(&sequence.to_le_bytes());
        head[15..23].copy_from_slice(&log_time.to_le_bytes());
        head[23..31].copy_from_slice(&publish_time.to_le_bytes());
        c.extend_from_slice(&head);
        encode(c);
        end_record(c, at);
        let ch = channel_id as usize;
        if ch >= self.chunk_index.len() {
            self.chunk_index.resize(ch + 1, Vec::new());
            self.channel_counts.resize(ch + 1, 0);
        }
        self.chunk_index[ch].push((log_time, at as u64));
        self.channel_counts[ch] += 1;
        self.chunk_bounds = Some(match self.chunk_bounds {
            None => (log_time, log_time),
            Some((s, e)) => (s.min(log_time), e.max(log_time)),
        });
        self.message_count += 1;
        if self.chunk.len() >= self.chunk_size {
            self.close_chunk()?;
        }
        Ok(())
    }

    /// Writes a metadata record (after closing the open chunk).
    pub fn metadata(&mut self, name: &str, map: &BTreeMap<String, String>) -> io::Result<()> {
        self.close_chunk()?;
        self.scratch.clear();
        let at = begin_record(&mut self.scratch, op::METADATA);
        self.scratch.string(name);
        self.scratch.map(map);
        end_record(&mut self.scratch, at);
        let (offset, length) = self.emit_scratch()?;
        self.metadata.push(Index {
            offset,
            length,
            name: name.into(),
            attachment: None,
        });
        Ok(())
    }

    /// Writes an attachment record (after closing the open chunk).
    pub fn attachment(
        &mut self,
        log_time: u64,
        create_time: u64,
        name: &str,
        media_type: &str,
        data: &[u8],
    ) -> io::Result<()> {
        self.close_chunk()?;
        let b = &mut self.scratch;
        b.clear();
        let at = begin_record(b, op::ATTACHMENT);
        b.u64(log_time);
        b.u64(create_time);
        b.string(name);
        b.string(media_type);
        b.u64(data.len() as u64);
        b.extend_from_slice(data);
        // The attachment's CRC covers its fields before the CRC (not opcode and length).
        let crc = crc32fast::hash(&b[at + 9..]);
        b.u32(crc);
        end_record(b, at);
        let (offset, length) = self.emit_scratch()?;
        self.attachments.push(Index {
            offset,
            length,
            name: name.into(),
            attachment: Some((log_time, create_time, data.len() as u64, media_type.into())),
        });
        Ok(())
    }

    /// Closes the open chunk and flushes the output: everything so far is readable by a
    /// streaming reader, also if the process dies next.
    pub fn flush(&mut self) -> io::Result<()> {
        self.close_chunk()?;
        self.sink.out.flush()
    }

    /// Compresses and writes the open chunk, then its message indexes.
    fn close_chunk(&mut self) -> io::Result<()> {
        if self.chunk.is_empty() {
            return Ok(());
        }
        let uncompressed_crc = crc32fast::hash(&self.chunk);
        let data: &[u8] = match self.compression {
            ChunkCompression::None => &self.chunk,
            ChunkCompression::Zstd(_) => {
                let z = self.zstd.as_mut().expect("made with the writer");
                self.compressed.clear();
                self.compressed
                    .reserve(zstd::zstd_safe::compress_bound(self.chunk.len()));
                z.compress_to_buffer(&self.chunk, &mut self.compressed)?;
                &self.compressed
            }
            ChunkCompression::Lz4(level) => {
                self.compressed.clear();
                let mut e = lz4::EncoderBuilder::new()
                    .level(level)
                    // No block checksums: the chunk has its own CRC, and some MCAP
                    // readers check block checksums wrongly.
                    .block_checksum(lz4::liblz4::BlockChecksum::NoBlockChecksum)
                    .build(std::mem::take(&mut self.compressed))?;
                e.write_all(&self.chunk)?;
                let (buf, r) = e.finish();
                self.compressed = buf;
                r?;
                &self.compressed
            }
        };
        let (start_ns, end_ns) = self.chunk_bounds.unwrap_or((0, 0));
        self.message_bounds = Some(match self.message_bounds {
            None => (start_ns, end_ns),
            Some((s, e)) => (s.min(start_ns), e.max(end_ns)),
        });
        let name = self.compression.name();
        let b = &mut self.scratch;
        b.clear();
        let at = begin_record(b, op::CHUNK);
        b.u64(start_ns);
        b.u64(end_ns);
        b.u64(self.chunk.len() as u64);
        b.u32(uncompressed_crc);
        b.string(name);
        b.u64(data.len() as u64);
        let len = (b.len() - at - 9 + data.len()) as u64;
        b[at + 1..at + 9].copy_from_slice(&len.to_le_bytes());
        let offset = self.sink.pos;
        self.sink.emit(b)?;
        self.sink.emit(data)?;
        let length = self.sink.pos - offset;
        let compressed_size = data.len() as u64;
        let uncompressed_size = self.chunk.len() as u64;

        let index_start = self.sink.pos;
        let mut offsets = Vec::with_capacity(self.chunk_index.len());
        let b = &mut self.scratch;
        b.clear();
        for (channel, entries) in self.chunk_index.iter().enumerate() {
            if entries.is_empty() {
                continue;
            }
            let channel = channel as u16;
            offsets.push((channel, index_start + b.len() as u64));
            let at = begin_record(b, op::MESSAGE_INDEX);
            b.u16(channel);
            b.u32((entries.len() * 16) as u32);
            for &(t, o) in entries {
                b.u64(t);
                b.u64(o);
            }
            end_record(b, at);
        }
        self.sink.emit(b)?;
        let message_index_length = b.len() as u64;
        self.chunks.push(ChunkIndex {
            start_ns,
            end_ns,
            offset,
            length,
            message_index_offsets: offsets,
            message_index_length,
            compression: name,
            compressed_size,
            uncompressed_size,
        });
        self.chunk.clear();
        self.chunk_bounds = None;
        // Emptied, not dropped: the next chunk reuses the vectors.
        for v in self.chunk_index.iter_mut() {
            v.clear();
        }
        Ok(())
    }

    /// Closes the data section and writes the summary, the footer and the closing magic.
    /// Returns the output (flushed).
    pub fn finish(mut self) -> io::Result<W> {
        self.close_chunk()?;
        let mut b = Vec::with_capacity(64);
        let at = begin_record(&mut b, op::DATA_END);
        b.u32(self.sink.crc.clone().finalize());
        end_record(&mut b, at);
        self.sink.emit(&b)?;

        // The summary section, in groups of one opcode each, then their offsets.
        let summary_start = self.sink.pos;
        let mut s = Vec::with_capacity(4096);
        let mut groups: Vec<(u8, u64, u64)> = Vec::new();
        let mut group = |s: &mut Vec<u8>, opcode: u8, fill: &mut dyn FnMut(&mut Vec<u8>)| {
            let start = s.len();
            fill(s);
            if s.len() > start {
                groups.push((
                    opcode,
                    summary_start + start as u64,
                    (s.len() - start) as u64,
                ));
            }
        };
        group(&mut s, op::SCHEMA, &mut |s| {
            for sc in &self.schemas {
                put_schema(s, sc);
            }
        });
        group(&mut s, op::CHANNEL, &mut |s| {
            for c in &self.channels {
                put_channel(s, c);
            }
        });
        group(&mut s, op::STATISTICS, &mut |s| {
            let at = begin_record(s, op::STATISTICS);
            let (start, end) = self.message_bounds.unwrap_or((0, 0));
            s.u64(self.message_count);
            s.u16(self.schemas.len() as u16);
            s.u32(self.channels.len() as u32);
            s.u32(self.attachments.len() as u32);
            s.u32(self.metadata.len() as u32);
            s.u32(self.chunks.len() as u32);
            s.u64(start);
            s.u64(end);
            let counts: Vec<_> = (self.channel_counts.iter().enumerate())
                .filter(|c| *c.1 > 0)
                .collect();
            s.u32((counts.len() * 10) as u32);
            for (c, &n) in counts {
                s.u16(c as u16);
                s.u64(n);
            }
            end_record(s, at);
        });
        group(&mut s, op::METADATA_INDEX, &mut |s| {
            for m in &self.metadata {
                let at = begin_record(s, op::METADATA_INDEX);
                s.u64(m.offset);
                s.u64(m.length);
                s.string(&m.name);
                end_record(s, at);
            }
        });
        group(&mut s, op::ATTACHMENT_INDEX, &mut |s| {
            for a in &self.attachments {
                let (log_time, create_time, size, media) =
                    a.attachment.as_ref().expect("an attachment's index");
                let at = begin_record(s, op::ATTACHMENT_INDEX);
                s.u64(a.offset);
                s.u64(a.length);
                s.u64(*log_time);
                s.u64(*create_time);
                s.u64(*size);
                s.string(&a.name);
                s.string(media);
                end_record(s, at);
            }
        });
        group(&mut s, op::CHUNK_INDEX, &mut |s| {
            for c in &self.chunks {
                let at = begin_record(s, op::CHUNK_INDEX);
                s.u64(c.start_ns);
                s.u64(c.end_ns);
                s.u64(c.offset);
                s.u64(c.length);
                s.u32((c.message_index_offsets.len() * 10) as u32);
                for &(ch, o) in &c.message_index_offsets {
                    s.u16(ch);
                    s.u64(o);
                }
                s.u64(c.message_index_length);
                s.string(c.compression);
                s.u64(c.compressed_size);
                s.u64(c.uncompressed_size);
                end_record(s, at);
            }
        });
        let summary_offset_start = summary_start + s.len() as u64;
        for (opcode, start, length) in groups {
            let at = begin_record(&mut s, op::SUMMARY_OFFSET);
            s.u8(opcode);
            s.u64(start);
            s.u64(length);
            end_record(&mut s, at);
        }
        // The footer; the summary CRC covers the summary section and the footer up to
        // (not including) the CRC itself.
        s.u8(op::FOOTER);
        s.u64(8 + 8 + 4);
        s.u64(summary_start);
        s.u64(summary_offset_start);
        let crc = crc32fast::hash(&s);
        s.u32(crc);
        s.extend_from_slice(MAGIC);
        self.sink.out.write_all(&s)?;
        self.sink.out.flush()?;
        Ok(self.sink.out)
    }
}

fn put_schema(b: &mut Vec<u8>, s: &Schema) {
    let at = begin_record(b, op::SCHEMA);
    b.u16(s.id);
    b.string(&s.name);
    b.string(&s.encoding);
    b.u32(s.data.len() as u32);
    b.extend_from_slice(&s.data);
    end_record(b, at);
}

fn put_channel(b: &mut Vec<u8>, c: &Channel) {
    let at = begin_record(b, op::CHANNEL);
    b.u16(c.id);
    b.u16(c.schema_id);
    b.string(&c.topic);
    b.string(&c.encoding);
    b.map(&BTreeMap::new());
    end_record(b, at);
}

/// Files written here, read back with the `mcap` crate's readers (streaming, and
/// indexed through the summary), with every CRC and offset checked from the bytes.
#[cfg(test)]
mod tests {
    use super::*;

    /// A message's channel, log time and data as written.
    type Written = Vec<(u16, u64, Vec<u8>)>;

    /// Two schemas, three channels (one with no messages), metadata and an attachment
    /// between chunks, messages of varied sizes over several chunks.
    fn sample(compression: ChunkCompression, chunk_size: usize) -> (Vec<u8>, Written) {
        let mut w = Writer::new(Vec::new(), "", "test", compression, chunk_size).unwrap();
        let a = w.add_schema("test.A", "protobuf", b"schema-a").unwrap();
        let b = w.add_schema("test.B", "jsonschema", b"{}").unwrap();
        let c1 = w.add_channel(a, "/one", "protobuf").unwrap();
        let c2 = w.add_channel(b, "/two", "json").unwrap();
        let _quiet = w.add_channel(a, "/quiet", "protobuf").unwrap();
        w.metadata("first", &BTreeMap::from([("k".into(), "v".into())]))
            .unwrap();
        let mut written = vec![];
        for i in 0..3000u64 {
            let (ch, len) = if i % 3 == 0 {
                (c2, 7)
            } else {
                (c1, 40 + i % 90)
            };
            let data: Vec<u8> = (0..len).map(|k| ((i * 31 + k * 7) % 251) as u8).collect();
            w.message(ch, i as u32 + 1, i * 1000, i * 1000 + 5, |buf| {
                buf.extend_from_slice(&data)
            })
            .unwrap();
            written.push((ch, i * 1000, data));
            if i == 1500 {
                w.attachment(7, 8, "in.toml", "application/toml", b"a = 1\n")
                    .unwrap();
                w.flush().unwrap();
            }
        }
        w.metadata("last", &BTreeMap::new()).unwrap();
        (w.finish().unwrap(), written)
    }

    const ALL: [ChunkCompression; 3] = [
        ChunkCompression::Zstd(-5),
        ChunkCompression::Lz4(0),
        ChunkCompression::None,
    ];

    #[test]
    fn every_message_streams_back_with_its_chunk_crcs_checked() {
        for c in ALL {
            let (bytes, written) = sample(c, 4096);
            let opts = enumset::EnumSet::only(mcap::read::Options::ValidateChunkCrcs);
            let got: Written = mcap::MessageStream::new_with_options(&bytes, opts)
                .unwrap()
                .map(|m| {
                    let m = m.unwrap();
                    (m.channel.id, m.log_time, m.data.into_owned())
                })
                .collect();
            assert_eq!(got, written, "{c:?}");
            let m = mcap::MessageStream::new(&bytes)
                .unwrap()
                .next()
                .unwrap()
                .unwrap();
            let s = m.channel.schema.as_ref().unwrap();
            assert_eq!((s.name.as_str(), &s.data[..]), ("test.B", &b"{}"[..]));
            assert_eq!((m.sequence, m.publish_time), (1, 5));
        }
    }

    #[test]
    fn the_summary_indexes_every_chunk_message_attachment_and_metadata() {
        for c in ALL {
            let (bytes, written) = sample(c, 4096);
            let s = mcap::Summary::read(&bytes).unwrap().unwrap();
            let st = s.stats.as_ref().unwrap();
            assert_eq!(st.message_count, written.len() as u64);
            assert_eq!((st.schema_count, st.channel_count), (2, 3));
            assert_eq!((st.attachment_count, st.metadata_count), (1, 2));
            assert_eq!(st.chunk_count as usize, s.chunk_indexes.len());
            assert!(s.chunk_indexes.len() > 5, "several chunks");
            assert_eq!(
                (st.message_start_time, st.message_end_time),
                (0, 2999 * 1000)
            );
            assert_eq!(st.channel_message_counts[&2], 1000);
            assert_eq!(s.channels.len(), 3);
            // Every message found again through its chunk's message index.
            let mut seen = vec![];
            for ci in &s.chunk_indexes {
                assert_eq!(ci.compression, c.name());
                let idx = s.read_message_indexes(&bytes, ci).unwrap();
                for (ch, entries) in idx {
                    for e in entries {
                        let m = s.seek_message(&bytes, ci, &e).unwrap();
                        assert_eq!((m.channel.id, m.log_time), (ch.id, e.log_time));
                        seen.push((m.channel.id, m.log_time, m.data.into_owned()));
                    }
                }
                // The chunk index's times bound its messages.
                let n = mcap::MessageStream::new(&bytes).unwrap().count();
                assert_eq!(n, written.len());
                assert!(ci.message_start_time <= ci.message_end_time);
            }
            seen.sort_by_key(|m| m.1);
            assert_eq!(seen, written);
            let a = &s.attachment_indexes[0];
            let att = mcap::read::attachment(&bytes, a).unwrap();
            assert_eq!(
                (att.name.as_str(), att.media_type.as_str(), &att.data[..]),
                ("in.toml", "application/toml", &b"a = 1\n"[..])
            );
            assert_eq!((att.log_time, att.create_time), (7, 8));
            let names: Vec<_> = s.metadata_indexes.iter().map(|m| m.name.clone()).collect();
            assert_eq!(names, ["first", "last"]);
            let m = mcap::read::metadata(&bytes, &s.metadata_indexes[0]).unwrap();
            assert_eq!(m.metadata["k"], "v");
        }
    }

    /// The CRCs the specification defines, recomputed from the file's bytes.
    #[test]
    fn data_summary_and_attachment_crcs_match_the_bytes() {
        let (bytes, _) = sample(ChunkCompression::Zstd(-5), 4096);
        let footer = mcap::read::footer(&bytes).unwrap();
        let footer_at = bytes.len() - 8 - (1 + 8 + 8 + 8 + 4);
        let summary = &bytes[footer.summary_start as usize..footer_at + 1 + 8 + 8 + 8];
        assert_eq!(crc32fast::hash(summary), footer.summary_crc);
        // The data end record is the 13 bytes before the summary.
        let data_end = footer.summary_start as usize - 13;
        assert_eq!(bytes[data_end], op::DATA_END);
        let crc = u32::from_le_bytes(bytes[data_end + 9..data_end + 13].try_into().unwrap());
        assert_eq!(crc, crc32fast::hash(&bytes[..data_end]));
        // The attachment's own CRC (its fields before the CRC) - the crate checks it.
        let s = mcap::Summary::read(&bytes).unwrap().unwrap();
        let a = &s.attachment_indexes[0];
        let rec = &bytes[a.offset as usize..(a.offset + a.length) as usize];
        let n = rec.len();
        let stored = u32::from_le_bytes(rec[n - 4..].try_into().unwrap());
        assert_eq!(stored, crc32fast::hash(&rec[9..n - 4]));
        assert_eq!(&bytes[..8], MAGIC);
        assert_eq!(&bytes[bytes.len() - 8..], MAGIC);
    }

    /// Cut anywhere, a streaming reader gets exactly the messages of the chunks that
    /// were written whole before the cut, in order.
    #[test]
    fn a_file_cut_anywhere_reads_back_its_whole_chunks() {
        let (bytes, written) = sample(ChunkCompression::Zstd(-5), 2048);
        let s = mcap::Summary::read(&bytes).unwrap().unwrap();
        for cut in (0..bytes.len()).step_by(997) {
            let whole: usize = s
                .chunk_indexes
                .iter()
                .filter(|ci| (ci.chunk_start_offset + ci.chunk_length) as usize <= cut)
                .map(|ci| {
                    let idx = s.read_message_indexes(&bytes, ci).unwrap();
                    idx.values().map(|v| v.len()).sum::<usize>()
                })
                .sum();
            let mut got = vec![];
            if let Ok(stream) = mcap::MessageStream::new(&bytes[..cut]) {
                for m in stream {
                    match m {
                        Ok(m) => got.push((m.channel.id, m.log_time, m.data.into_owned())),
                        Err(_) => break,
                    }
                }
            }
            assert_eq!(got.len(), whole, "cut at {cut}");
            assert_eq!(got[..], written[..got.len()]);
        }
    }

    /// What a flush promises: the bytes written so far end on a whole record.
    #[test]
    fn a_flush_leaves_whole_records_behind() {
        let mut w = Writer::new(Vec::new(), "", "t", ChunkCompression::Lz4(0), 1 << 20).unwrap();
        let s = w.add_schema("s", "protobuf", b"").unwrap();
        let c = w.add_channel(s, "/c", "protobuf").unwrap();
        for i in 0..10 {
            w.message(c, i, i as u64, i as u64, |b| b.extend_from_slice(b"xyz"))
                .unwrap();
        }
        w.flush().unwrap();
        let bytes = w.sink.out.clone();
        let n = mcap::MessageStream::new_with_options(
            &bytes,
            enumset::EnumSet::only(mcap::read::Options::IgnoreEndMagic),
        )
        .unwrap()
        .take_while(|m| m.is_ok())
        .count();
        assert_eq!(n, 10);
    }
}
