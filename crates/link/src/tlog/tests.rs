use super::*;
use crate::dialect::*;
use mavlink_core::MavHeader;

fn hb() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_FIXED_WING,
        autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

fn header(seq: u8) -> MavHeader {
    MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: seq,
    }
}

fn v2(seq: u8) -> Vec<u8> {
    let mut v = Vec::new();
    crate::frame::encode(header(seq), &hb(), &mut v);
    v
}

fn v1(seq: u8) -> Vec<u8> {
    let mut v = Vec::new();
    mavlink_core::write_v1_msg(&mut v, header(seq), &hb()).unwrap();
    v
}

/// A v2 frame of id 178 (ArduPilot's AHRS2, not in our dialect), 24-byte payload.
fn unknown() -> Vec<u8> {
    let mut f = vec![0xFD, 24, 0, 0, 9, 1, 1, 178, 0, 0];
    f.extend([0x11; 24]);
    f.extend([0xAB, 0xCD]);
    f
}

fn accounted(s: &TlogStats) {
    assert_eq!(
        s.bytes_total,
        s.bytes_in_records + s.skipped_bytes + s.truncated_tail_bytes,
        "{s:?}"
    );
}

#[test]
fn writer_then_reader_round_trip_v1_v2_unknown() {
    let mut w = TlogWriter::new(Vec::new());
    let frames = [v2(0), v1(1), unknown(), v2(2)];
    for (k, f) in frames.iter().enumerate() {
        w.write_record(1_000_000 + k as u64 * 25_000, f).unwrap();
    }
    assert_eq!(w.stats().records, 4);
    let bytes = w.into_inner();
    let mut r = TlogReader::from_bytes(bytes);
    let got: Vec<(u64, u8)> = (&mut r).map(|m| (m.time_us, m.header.sequence)).collect();
    assert_eq!(got, vec![(1_000_000, 0), (1_025_000, 1), (1_075_000, 2)]);
    let s = r.stats();
    assert_eq!(s.messages, 3);
    assert_eq!(s.v1_frames, 1);
    assert_eq!(s.unknown_ids.get(&178), Some(&1));
    assert_eq!(s.by_id.get(&0), Some(&3));
    assert!(s.clean(), "{s:?}");
    accounted(s);
}

#[test]
fn garbage_between_records_is_skipped_and_counted() {
    let mut w = TlogWriter::new(Vec::new());
    w.write_record(10, &v2(0)).unwrap();
    let mut bytes = w.into_inner();
    bytes.extend([0xFD, 0x00, 0xFE, 0x42, 0x13, 0x37, 0xFD]); // garbage with start bytes
    let mut w = TlogWriter::new(bytes);
    w.write_record(20, &v2(1)).unwrap();
    // A record whose CRC is broken, then a good one.
    let mut bad = v2(2);
    let n = bad.len();
    bad[n - 1] ^= 0xFF;
    w.write_record(30, &bad).unwrap();
    w.write_record(40, &v1(3)).unwrap();
    let mut r = TlogReader::from_bytes(w.into_inner());
    let seqs: Vec<u8> = (&mut r).map(|m| m.header.sequence).collect();
    assert_eq!(seqs, vec![0, 1, 3]);
    let s = r.stats();
    assert_eq!(s.bad_records, 2, "{s:?}");
    assert_eq!(s.resyncs, 2);
    assert_eq!(s.skipped_bytes, 7 + 8 + bad.len() as u64);
    accounted(s);
}

#[test]
fn truncated_tail_is_counted() {
    for cut in [1usize, 5, 8, 9, 12, 20] {
        let mut w = TlogWriter::new(Vec::new());
        w.write_record(10, &v2(0)).unwrap();
        w.write_record(20, &v2(1)).unwrap();
        let mut bytes = w.into_inner();
        let full = bytes.len();
        bytes.truncate(full - (8 + v2(1).len()) + cut.min(8 + v2(1).len() - 1));
        let mut r = TlogReader::from_bytes(bytes);
        assert_eq!((&mut r).count(), 1, "cut {cut}");
        let s = r.stats();
        assert_eq!(s.truncated_tail_bytes, cut as u64, "{s:?}");
        assert_eq!(s.skipped_bytes, 0);
        accounted(s);
    }
}

#[test]
fn random_garbage_never_panics_and_accounts_for_every_byte() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    for _ in 0..50 {
        let mut w = TlogWriter::new(Vec::new());
        let mut t = 1_700_000_000_000_000u64;
        for k in 0..40u8 {
            t += 20_000;
            w.write_record(t, &if k % 3 == 0 { v1(k) } else { v2(k) })
                .unwrap();
        }
        let mut bytes = w.into_inner();
        for _ in 0..20 {
            let i = rng.gen_range(0..bytes.len());
            bytes[i] = rng.gen();
        }
        let mut r = TlogReader::from_bytes(bytes);
        let n = (&mut r).count();
        assert!(n <= 40);
        accounted(r.stats());
    }
}

#[test]
fn writer_creates_a_file_that_the_reader_opens() {
    let p = std::env::temp_dir().join(format!("mavftc-tlog-unit-{}.tlog", std::process::id()));
    let mut w = TlogWriter::create(&p).unwrap();
    w.write_record(5, &v2(9)).unwrap();
    w.flush().unwrap();
    drop(w);
    let mut r = TlogReader::open(&p).unwrap();
    let m = r.next().unwrap();
    assert_eq!((m.time_us, m.header.sequence), (5, 9));
    assert_eq!(r.last_raw(), &v2(9)[..]);
    let _ = std::fs::remove_file(&p);
}
