//! `identify_input` on the shared ArduPlane log: the series is built from a real tlog and the
//! fit meets issue 12's held-out target. Skipped (with a message) when ../shared (or
//! $MAVFTC_SHARED) is absent. The tlog reader here is private to this test (8-byte big-endian
//! µs + one frame); the product's shared reader lives elsewhere.

use mavftc_core::identify::{fit, Options, Template};
use mavftc_link::frame::FrameParser;
use mavftc_link::identify_input::series_from_messages;
use std::path::PathBuf;

fn shared() -> Option<PathBuf> {
    let root = std::env::var_os("MAVFTC_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/work/shared"));
    let p = root.join("data/arduplane/nominal_calm.tlog");
    p.exists().then_some(p)
}

fn read(
    bytes: &[u8],
) -> Vec<(
    u64,
    mavlink_core::MavHeader,
    mavftc_link::dialect::MavMessage,
)> {
    let (mut out, mut i) = (Vec::new(), 0);
    let mut parser = FrameParser::new();
    while i + 10 <= bytes.len() {
        let t = u64::from_be_bytes(bytes[i..i + 8].try_into().unwrap());
        let s = i + 8;
        let len = match bytes[s] {
            0xFD => 12 + bytes[s + 1] as usize + if bytes[s + 2] & 1 == 1 { 13 } else { 0 },
            0xFE => 8 + bytes[s + 1] as usize,
            _ => 1,
        };
        let e = (s + len).min(bytes.len());
        parser.push(&bytes[s..e]);
        while let Some((h, m, _)) = parser.next_frame() {
            out.push((t, h, m));
        }
        i = e;
    }
    out
}

#[test]
fn nominal_calm_is_identified_within_the_held_out_target() {
    let Some(log) = shared() else {
        eprintln!("skipped: shared ArduPlane data not found (set MAVFTC_SHARED)");
        return;
    };
    let tpl_text = include_str!("../../../airframes/arduplane-plane.toml");
    let tpl = Template::from_toml_str(tpl_text).unwrap();
    let series = series_from_messages(read(&std::fs::read(log).unwrap()), &tpl).unwrap();
    assert!(series.len() > 5000, "{}", series.len());
    let id = fit(&series, &tpl, &Options::default()).unwrap();
    eprintln!("{}", id.table());
    for a in &id.axes {
        assert!(a.rms_holdout_rad_s2 <= 0.12, "{a:?}");
    }
    assert!(
        id.kept.iter().any(|k| k.term == "rudder"),
        "ArduPlane mixes rudder with aileron: {:?}",
        id.kept
    );
}
