//! Compiles `schemas/` with the pure-Rust `protox` compiler (no system `protoc`) into
//! Rust types, and keeps the FileDescriptorSet (with imports) for the MCAP Schema
//! records. Also records the git commit the binary was built from, when known.

use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR is set by cargo"));
    let files = [
        "schemas/chutesim.proto",
        "schemas/foxglove/Geometry.proto",
        "schemas/foxglove/Log.proto",
        "schemas/foxglove/SceneUpdate.proto",
    ];
    println!("cargo:rerun-if-changed=schemas");
    let fds = protox::Compiler::new(["schemas"])
        .and_then(|mut c| {
            c.include_imports(true).include_source_info(false);
            c.open_files(files)?;
            Ok(c.file_descriptor_set())
        })
        .unwrap_or_else(|e| panic!("schemas: {e}"));
    std::fs::write(
        out.join("descriptor_set.bin"),
        prost::Message::encode_to_vec(&fds),
    )
    .expect("write descriptor set");
    prost_build::Config::new()
        .compile_fds(fds)
        .unwrap_or_else(|e| panic!("prost-build: {e}"));

    let commit = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    println!("cargo:rustc-env=CHUTESIM_GIT_COMMIT={commit}");
    println!("cargo:rerun-if-changed=.git/HEAD");
}
