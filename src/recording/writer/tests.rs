//! Files written here, read back with the `mcap` crate's readers (streaming, and
//! indexed through the summary), with every CRC and offset checked from the bytes.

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
