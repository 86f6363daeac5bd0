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
//! `mcap` crate's readers, linear and indexed; the interop checks with Python's `mcap`,
//! Foxglove's TypeScript `@mcap/core` and `rerun mcap convert`.

use format::{begin_record, end_record, op, put_channel, put_schema, Put, MAGIC};
use std::collections::BTreeMap;
use std::io::{self, Write};

mod format;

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

/// What the summary's chunk index record says of a chunk.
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

/// Where a metadata or attachment record is, for the summary's index records.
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
                // Independent 64 KB blocks: a sixth faster than linked ones on a run's
                // chunks and no larger (measured: 19.9 against 23.7 ms, 7.23 against
                // 7.41 MB for a 23-ft run), and each block decodes on its own.
                let mut e = lz4::EncoderBuilder::new()
                    .level(level)
                    .block_mode(lz4::BlockMode::Independent)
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

#[cfg(test)]
mod tests;
