//! MAVLink code generation only: `dialect/mavftc.xml` (which includes the vendored
//! `common.xml` → `standard.xml` → `minimal.xml`) → `$OUT_DIR/mavftc.rs`.
use std::path::PathBuf;

fn main() {
    let dir =
        PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"))
            .join("../../dialect");
    for f in [
        "mavftc.xml",
        "ardupilot_subset.xml",
        "common.xml",
        "standard.xml",
        "minimal.xml",
    ] {
        println!("cargo:rerun-if-changed={}", dir.join(f).display());
    }
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let xml = dir.join("mavftc.xml");
    if let Err(e) =
        mavlink_bindgen::generate(mavlink_bindgen::XmlDefinitions::Files(vec![xml]), &out)
    {
        panic!("MAVLink code generation from dialect/mavftc.xml failed: {e}");
    }
    // The generated file starts with inner attributes, so it must be a module file of its own:
    // a wrapper with an absolute #[path] lets `src/link/dialect.rs` include it.
    let wrapper = format!(
        "#[path = {:?}]\npub mod mavftc;\n",
        out.join("mavftc.rs").display().to_string()
    );
    if let Err(e) = std::fs::write(out.join("dialect_module.rs"), wrapper) {
        panic!("writing dialect_module.rs: {e}");
    }
}
