//! Compiles `schemas/*.proto` with the pure-Rust `protox` compiler (no system `protoc`)
//! into Rust types, and keeps the FileDescriptorSet for the MCAP Schema records.

use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR is set by cargo"));
    let files = ["schemas/chutesim.proto"];
    for f in files {
        println!("cargo:rerun-if-changed={f}");
    }
    let fds = protox::compile(files, ["schemas"]).unwrap_or_else(|e| panic!("schemas: {e}"));
    std::fs::write(
        out.join("chutesim_descriptor.bin"),
        prost::Message::encode_to_vec(&fds),
    )
    .expect("write descriptor set");
    prost_build::Config::new()
        .compile_fds(fds)
        .unwrap_or_else(|e| panic!("prost-build: {e}"));
}
