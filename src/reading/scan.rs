//! The walk through a recording's records, bounded by what the file can hold.
//!
//! Written here rather than taken whole from the `mcap` crate's readers for two reasons:
//! they do not say at which byte a malformed record starts (a user with a damaged file
//! needs that), and `ChunkFlattener` sets no record length limit, so a corrupt length
//! inside a chunk reaches an allocation of that size (an abort, not an error). The
//! framing walked here is the spec's (opcode, u64 length, body); every record is still
//! parsed by the crate (`parse_record`), and a chunk's records are decompressed and
//! CRC-checked by the crate's sans-I/O reader, with a length limit set from the chunk's
//! declared size.

use super::{ChannelInfo, RawMessage, Recording};
use mcap::records::{op, Record};
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use std::borrow::Cow;

/// The largest decompressed chunk accepted. A chunk that declares more is taken as
/// damaged: this program's writer closes its chunks at about 1 MiB, other writers at a
/// few MiB; 1 GiB leaves room for any of them while keeping what a corrupt size can make
/// the reader reserve bounded.
pub const MAX_CHUNK_BYTES: u64 = 1 << 30;

/// Opcode, u64 length: what precedes every record's body.
const RECORD_HEAD: usize = 9;

/// A record's kind, for messages.
fn kind(opcode: u8) -> Cow<'static, str> {
    Cow::Borrowed(match opcode {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics",
        op::METADATA => "metadata",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset",
        op::DATA_END => "data end",
        other => return Cow::Owned(format!("unknown opcode 0x{other:02x}")),
    })
}

/// Bytes in a human unit.
fn size(n: u64) -> String {
    if n < 10_000 {
        format!("{n} bytes")
    } else if n < 10_000_000 {
        format!("{:.1} kB", n as f64 * 1e-3)
    } else {
        format!("{:.3e} bytes", n as f64)
    }
}

/// A walk over a record body's fields, checking each declared length against what is
/// left of the body.
struct Fields<'a> {
    body: &'a [u8],
    at: usize,
}

impl Fields<'_> {
    fn skip(&mut self, n: u64) -> Option<()> {
        let left = (self.body.len() - self.at) as u64;
        (n <= left).then(|| self.at += n as usize)
    }

    fn len32(&mut self) -> Option<u64> {
        let b = self.body.get(self.at..self.at + 4)?;
        self.at += 4;
        Some(u32::from_le_bytes(b.try_into().expect("4 bytes")) as u64)
    }

    /// A u32-prefixed string or byte array.
    fn string(&mut self) -> Option<()> {
        let n = self.len32()?;
        self.skip(n)
    }

    /// A map of strings to strings: a u32 byte length, then the pairs, filling it.
    fn string_map(&mut self) -> Option<()> {
        let n = self.len32()?;
        let end = self.at as u64 + n;
        if end > self.body.len() as u64 {
            return None;
        }
        while (self.at as u64) < end {
            self.string()?;
            self.string()?;
        }
        (self.at as u64 == end).then_some(())
    }
}

/// Whether every length-prefixed field of a record body (strings, maps, the byte arrays
/// of schemas and attachments) fits in the body. The `mcap` crate reserves a string's
/// declared length before reading it (a 4-byte length in a damaged schema record asked
/// for 4 GiB) and slices an attachment's body without checking its length (a panic): a
/// body is parsed only once its lengths are known to fit. Layouts: the MCAP spec's.
fn fields_fit(opcode: u8, body: &[u8]) -> bool {
    let mut f = Fields { body, at: 0 };
    let ok = match opcode {
        op::HEADER => f.string().and_then(|_| f.string()),
        op::SCHEMA => f
            .skip(2)
            .and_then(|_| f.string())
            .and_then(|_| f.string())
            .and_then(|_| f.string()),
        op::CHANNEL => f
            .skip(4)
            .and_then(|_| f.string())
            .and_then(|_| f.string())
            .and_then(|_| f.string_map()),
        op::CHUNK => f.skip(28).and_then(|_| f.string()).and_then(|_| f.skip(8)),
        op::CHUNK_INDEX => f
            .skip(32)
            .and_then(|_| f.string())
            .and_then(|_| f.skip(8))
            .and_then(|_| f.string())
            .and_then(|_| f.skip(16)),
        op::ATTACHMENT => f
            .skip(16)
            .and_then(|_| f.string())
            .and_then(|_| f.string())
            .and_then(|_| {
                let b = f.body.get(f.at..f.at + 8)?;
                f.at += 8;
                f.skip(u64::from_le_bytes(b.try_into().expect("8 bytes")))
            })
            .and_then(|_| f.skip(4)),
        op::ATTACHMENT_INDEX => f.skip(40).and_then(|_| f.string()).and_then(|_| f.string()),
        op::METADATA => f.string().and_then(|_| f.string_map()),
        op::METADATA_INDEX => f.skip(16).and_then(|_| f.string()),
        op::STATISTICS => f.skip(42).and_then(|_| f.string()),
        op::MESSAGE_INDEX => f.skip(2).and_then(|_| f.string()),
        _ => Some(()),
    };
    ok.is_some()
}

/// The records of `bytes` from `pos` on (no magic expected there): each with its byte
/// offset (counted from `base`, where `bytes` starts in the file), opcode and body; a
/// record whose declared length runs past the end is an error naming its offset, and
/// ends the walk.
pub struct Records<'a> {
    bytes: &'a [u8],
    pos: usize,
    base: u64,
    done: bool,
}

impl<'a> Records<'a> {
    pub fn new(bytes: &'a [u8], pos: usize, base: u64) -> Self {
        Records {
            bytes,
            pos,
            base,
            done: false,
        }
    }
}

/// One framed record: offset in the file, opcode, body.
pub type Framed<'a> = (u64, u8, &'a [u8]);

impl<'a> Iterator for Records<'a> {
    type Item = Result<Framed<'a>, String>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done || self.pos >= self.bytes.len() {
            return None;
        }
        let (pos, at) = (self.pos, self.base + self.pos as u64);
        let rest = self.bytes.len() - pos;
        if rest < RECORD_HEAD {
            self.done = true;
            return Some(Err(format!(
                "the file ends inside the record that starts at byte {at} ({rest} of its 9 header bytes)"
            )));
        }
        let opcode = self.bytes[pos];
        let len = u64::from_le_bytes(
            self.bytes[pos + 1..pos + RECORD_HEAD]
                .try_into()
                .expect("8 bytes"),
        );
        let room = (rest - RECORD_HEAD) as u64;
        if len > room {
            self.done = true;
            return Some(Err(format!(
                "the {} record at byte {at} declares {}, but only {} follow it (the file is cut short there, or the record is damaged)",
                kind(opcode),
                size(len),
                size(room)
            )));
        }
        self.pos = pos + RECORD_HEAD + len as usize;
        Some(Ok((at, opcode, &self.bytes[pos + RECORD_HEAD..self.pos])))
    }
}

/// Parses one record, turning the crate's error into text.
pub fn parse(opcode: u8, body: &[u8]) -> Result<Record<'_>, String> {
    if !fields_fit(opcode, body) {
        return Err("a length inside it runs past its end".into());
    }
    mcap::read::parse_record(opcode, body).map_err(|e| e.to_string())
}

/// Keeps a schema, channel or message (inside or outside a chunk) in `rec`.
fn keep(rec: &mut Recording, r: Record<'_>) {
    match r {
        Record::Schema { header, data } => {
            rec.schemas
                .insert(header.id, (header.name, data.into_owned()));
        }
        Record::Channel(c) => {
            let schema = rec
                .schemas
                .get(&c.schema_id)
                .map(|s| s.0.clone())
                .unwrap_or_default();
            rec.channels.insert(
                c.id,
                ChannelInfo {
                    topic: c.topic,
                    schema,
                    encoding: c.message_encoding,
                },
            );
        }
        Record::Message { header, data } => rec.messages.push(RawMessage {
            channel: header.channel_id,
            log_time_ns: header.log_time,
            data: data.into_owned(),
        }),
        Record::Metadata(m) => rec.metadata.push((m.name, m.metadata)),
        Record::Attachment { header, data, .. } => {
            rec.attachments
                .push((header.name, header.media_type, data.into_owned()))
        }
        _ => {}
    }
}

/// The records of one chunk (`record`: its opcode, length and body), decompressed and
/// checked against the chunk's CRC. Nothing of a chunk that fails is kept.
fn chunk_records(record: &[u8]) -> Result<Vec<Record<'static>>, String> {
    let body = &record[RECORD_HEAD..];
    let header = match parse(op::CHUNK, body)? {
        Record::Chunk { header, .. } => header,
        _ => return Err("not a chunk".into()),
    };
    if header.uncompressed_size > MAX_CHUNK_BYTES {
        return Err(format!(
            "it declares {} uncompressed, beyond the {} a chunk may hold",
            size(header.uncompressed_size),
            size(MAX_CHUNK_BYTES)
        ));
    }
    if header.compression.is_empty() && header.uncompressed_size != header.compressed_size {
        return Err(format!(
            "uncompressed, it declares {} of records in {}",
            size(header.uncompressed_size),
            size(header.compressed_size)
        ));
    }
    // No record inside can be longer than the chunk's declared content; the crate's
    // reader then reserves at most that much, and stops at the declared size.
    let limit = (header.uncompressed_size as usize).max(RECORD_HEAD);
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(limit),
    );
    let mut fed = false;
    let mut out = vec![];
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| e.to_string())? {
            LinearReadEvent::ReadRequest(_) if !fed => {
                reader.insert(record.len()).copy_from_slice(record);
                reader.notify_read(record.len());
                fed = true;
            }
            // All of the chunk was given: the end of it.
            LinearReadEvent::ReadRequest(_) => reader.notify_read(0),
            LinearReadEvent::Record { opcode, data } => {
                let r =
                    parse(opcode, data).map_err(|e| format!("its {} record: {e}", kind(opcode)))?;
                out.push(r.into_owned());
            }
        }
    }
    Ok(out)
}

/// Reads what `bytes` holds into a recording; `Err` only when it is not MCAP at all.
pub(super) fn scan(bytes: &[u8]) -> Result<Recording, String> {
    if bytes.len() < 8 || &bytes[..8] != mcap::MAGIC {
        return Err("it does not start with the MCAP magic bytes".into());
    }
    let mut rec = Recording {
        bytes: bytes.len(),
        ..Default::default()
    };
    // The end of the last record read whole; past the data section's end or not.
    let mut read_to = 8usize;
    let mut saw_footer = false;
    let mut in_summary = false;
    let mut problem: Option<String> = None;
    for framed in Records::new(bytes, 8, 0) {
        let (pos, opcode, body) = match framed {
            Ok((at, opcode, body)) => (at as usize, opcode, body),
            Err(e) => {
                problem = Some(e);
                break;
            }
        };
        let end = pos + RECORD_HEAD + body.len();
        let record = &bytes[pos..end];
        let at = |why: String| format!("the {} record at byte {pos}: {why}", kind(opcode));
        if pos == 8 && opcode != op::HEADER {
            return Err(format!(
                "the record at byte 8 is a {} record, not the header every MCAP file starts with",
                kind(opcode)
            ));
        }
        match opcode {
            op::HEADER => {
                if let Err(e) = parse(opcode, body) {
                    problem = Some(at(e));
                    break;
                }
            }
            op::CHUNK => match chunk_records(record) {
                Ok(records) => records.into_iter().for_each(|r| keep(&mut rec, r)),
                Err(e) => {
                    problem = Some(at(e));
                    break;
                }
            },
            op::DATA_END => match parse(opcode, body) {
                Ok(Record::DataEnd(d)) => {
                    let computed = crc32fast::hash(&bytes[..pos]);
                    if d.data_section_crc != 0 && d.data_section_crc != computed {
                        problem = Some(format!(
                            "the data section (bytes 0 to {pos}) fails its CRC (saved {:08x}, computed {computed:08x}): a record in it is damaged",
                            d.data_section_crc
                        ));
                    }
                    in_summary = true;
                }
                Ok(_) => {}
                Err(e) => {
                    problem = Some(at(e));
                    break;
                }
            },
            op::FOOTER => {
                let footer = match parse(opcode, body) {
                    Ok(Record::Footer(f)) => f,
                    Ok(_) => break,
                    Err(e) => {
                        problem = Some(at(e));
                        break;
                    }
                };
                saw_footer = true;
                // The summary CRC runs from the summary's start through the footer's
                // summary_offset_start field.
                let start = footer.summary_start as usize;
                let crc_end = pos + RECORD_HEAD + 16;
                if footer.summary_crc != 0 && footer.summary_start != 0 {
                    let computed = (start <= pos).then(|| crc32fast::hash(&bytes[start..crc_end]));
                    if computed != Some(footer.summary_crc) {
                        problem.get_or_insert(format!(
                            "the summary section (from byte {start}) fails the footer's CRC: the index is damaged (the data section was read whole)"
                        ));
                    }
                }
                let tail = &bytes[end..];
                if tail.len() < 8 || &tail[..8] != mcap::MAGIC {
                    problem.get_or_insert(format!(
                        "the footer at byte {pos} is not followed by the closing magic bytes"
                    ));
                } else if tail.len() > 8 {
                    problem.get_or_insert(format!(
                        "{} after the closing magic bytes at byte {} (not part of the recording; ignored)",
                        size(tail.len() as u64 - 8),
                        end + 8
                    ));
                }
                read_to = end;
                break;
            }
            _ => match parse(opcode, body) {
                Ok(r) => keep(&mut rec, r),
                Err(e) => {
                    // Past the data section a damaged index costs nothing that was
                    // recorded: say so and stop.
                    problem = Some(if in_summary {
                        format!("{} (the data section was read whole)", at(e))
                    } else {
                        at(e)
                    });
                    break;
                }
            },
        }
        read_to = end;
    }
    // Without a sound header record after the magic, nothing says this is a recording.
    if read_to == 8 {
        return Err(problem.map_or_else(
            || "it ends after the magic bytes, without a header record".into(),
            |p| format!("no header record after the magic bytes ({p})"),
        ));
    }
    if !saw_footer && problem.is_none() {
        problem = Some(format!(
            "the file ends at byte {read_to} without its summary and footer (the writer did not finish)"
        ));
    }
    // A complete file: summary and footer present, and nothing in the data damaged (bytes
    // after the end, or a damaged index alone, leave every record readable).
    rec.complete = saw_footer
        && problem
            .as_deref()
            .is_none_or(|p| p.contains("(not part of the recording; ignored)"));
    rec.problem = problem;
    Ok(rec)
}
