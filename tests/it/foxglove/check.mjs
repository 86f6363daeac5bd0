// Reads an MCAP file with Foxglove's own MCAP library (the TypeScript `@mcap/core`,
// what the Foxglove app opens files with): through the summary and its indexes, and
// record by record with the chunk CRCs checked. Prints one JSON object.
// Run by tests/it/recording.rs (interop_foxglove_reader_reads_every_record) from a
// folder where .ci/run installed the pinned packages.
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { FileHandleReadable } from "@mcap/nodejs";
import { open, readFile } from "node:fs/promises";

const path = process.argv[2];
const decompressHandlers = await loadDecompressHandlers();
const fh = await open(path, "r");
const reader = await McapIndexedReader.Initialize({
  readable: new FileHandleReadable(fh),
  decompressHandlers,
});
const indexed = {};
let last = -1n;
let ordered = true;
for await (const m of reader.readMessages()) {
  const t = reader.channelsById.get(m.channelId).topic;
  indexed[t] = (indexed[t] ?? 0) + 1;
  if (m.logTime < last) ordered = false;
  last = m.logTime;
}
const metadata = [];
for await (const m of reader.readMetadata()) metadata.push(m.name);
const attachments = [];
for await (const a of reader.readAttachments()) attachments.push([a.name, a.data.length]);
await fh.close();

const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(await readFile(path));
const records = {};
for (let r; (r = stream.nextRecord()); ) records[r.type] = (records[r.type] ?? 0) + 1;

console.log(
  JSON.stringify({
    indexed,
    ordered,
    chunks: reader.chunkIndexes.length,
    message_count: Number(reader.statistics.messageCount),
    metadata,
    attachments,
    records,
    done: stream.done(),
  }),
);
