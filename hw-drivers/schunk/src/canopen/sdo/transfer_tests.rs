//! SDO client against SDO server: whole transfers, aborts, timeouts, protocol errors.

use std::time::{Duration, Instant};

use proptest::prelude::*;

use super::client::{SdoErrorKind, SdoOp};
use super::*;

const NODE: u8 = 5;
const TIMEOUT: Duration = Duration::from_millis(500);

fn node() -> NodeId {
    NodeId::new(NODE).unwrap()
}

fn f(id: u16, d: &[u8]) -> CanFrame {
    CanFrame::new(id, d).unwrap()
}

const U8: ObjectAddr = ObjectAddr::new(0x1001, 0);
const U16: ObjectAddr = ObjectAddr::new(0x6040, 0);
const U32: ObjectAddr = ObjectAddr::new(0x1000, 0);
const I24: ObjectAddr = ObjectAddr::new(0x2000, 3);
const RO: ObjectAddr = ObjectAddr::new(0x6064, 0);
const NAME: ObjectAddr = ObjectAddr::new(0x1008, 0);
const DOMAIN: ObjectAddr = ObjectAddr::new(0x2F00, 1);
const EMPTY: ObjectAddr = ObjectAddr::new(0x2F00, 2);

const TWENTY: [u8; 20] = [
    1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20,
];

fn dictionary() -> MemoryDictionary {
    let mut od = MemoryDictionary::new();
    od.insert(U8, Access::ReadWrite, &[0x00]);
    od.insert(U16, Access::ReadWrite, &[0x06, 0x00]);
    od.insert(U32, Access::ReadWrite, &0x0002_0192u32.to_le_bytes());
    od.insert(I24, Access::ReadWrite, &[1, 2, 3]);
    od.insert(RO, Access::ReadOnly, &1234i32.to_le_bytes());
    od.insert(
        ObjectAddr::new(0x1018, 1),
        Access::ReadOnly,
        &[0x5A, 0, 0, 0],
    );
    od.insert_domain(NAME, Access::ReadOnly, &TWENTY);
    od.insert_domain(DOMAIN, Access::ReadWrite, &[]);
    od.insert_domain(EMPTY, Access::ReadWrite, &[]);
    od.insert(ObjectAddr::new(0x2F01, 0), Access::WriteOnly, &[0; 4]);
    od
}

/// Runs a transfer to its end: client frames to the server, server frames to the client.
/// Returns the outcome and every frame on the bus, in order.
fn run(
    client: &mut SdoClient,
    server: &mut SdoServer,
    od: &mut MemoryDictionary,
    first: CanFrame,
) -> (Result<Vec<u8>, SdoFailure>, Vec<CanFrame>) {
    let now = Instant::now();
    let mut bus = vec![first];
    let mut to_server = first;
    for _ in 0..10_000 {
        let Some(reply) = server.on_frame(&to_server, od) else {
            panic!("server did not answer {to_server}");
        };
        bus.push(reply);
        match client.on_frame(&reply, now) {
            SdoClientEvent::Send(next) => {
                bus.push(next);
                to_server = next;
            }
            SdoClientEvent::Finished(data) => return (Ok(data), bus),
            SdoClientEvent::Failed(failure) => {
                if let Some(abort) = failure.abort {
                    bus.push(abort);
                    assert_eq!(server.on_frame(&abort, od), None);
                }
                return (Err(failure), bus);
            }
            SdoClientEvent::Ignored => panic!("client ignored {reply}"),
        }
    }
    panic!("transfer did not end");
}

fn read(
    od: &mut MemoryDictionary,
    addr: ObjectAddr,
) -> (Result<Vec<u8>, SdoFailure>, Vec<CanFrame>) {
    let mut client = SdoClient::new(node(), TIMEOUT);
    let mut server = SdoServer::new(node());
    let first = client.read(addr, Instant::now()).unwrap();
    let out = run(&mut client, &mut server, od, first);
    assert!(!client.is_busy() && !server.is_busy());
    out
}

fn write(
    od: &mut MemoryDictionary,
    addr: ObjectAddr,
    data: &[u8],
) -> (Result<Vec<u8>, SdoFailure>, Vec<CanFrame>) {
    let mut client = SdoClient::new(node(), TIMEOUT);
    let mut server = SdoServer::new(node());
    let first = client.write(addr, data, Instant::now()).unwrap();
    let out = run(&mut client, &mut server, od, first);
    assert!(!client.is_busy() && !server.is_busy());
    out
}

fn aborted(out: Result<Vec<u8>, SdoFailure>) -> AbortCode {
    match out {
        Err(SdoFailure {
            error:
                SdoClientError {
                    kind: SdoErrorKind::Aborted(code),
                    ..
                },
            abort: None,
        }) => code,
        other => panic!("expected a server abort, got {other:?}"),
    }
}

#[test]
fn expedited_reads_of_1_2_3_4_bytes() {
    let mut od = dictionary();
    for (addr, expected, cmd) in [
        (U8, &[0x00][..], 0x4F),
        (U16, &[0x06, 0x00][..], 0x4B),
        (I24, &[1, 2, 3][..], 0x47),
        (U32, &[0x92, 0x01, 0x02, 0x00][..], 0x43),
    ] {
        let (out, bus) = read(&mut od, addr);
        assert_eq!(out.unwrap(), expected, "{addr}");
        let [i0, i1] = addr.index.to_le_bytes();
        assert_eq!(bus.len(), 2);
        assert_eq!(bus[0], f(0x605, &[0x40, i0, i1, addr.sub, 0, 0, 0, 0]));
        let mut resp = [cmd, i0, i1, addr.sub, 0, 0, 0, 0];
        resp[4..4 + expected.len()].copy_from_slice(expected);
        assert_eq!(bus[1], f(0x585, &resp));
    }
}

#[test]
fn expedited_writes_of_1_2_4_bytes() {
    let mut od = dictionary();
    for (addr, data, cmd) in [
        (U8, &[0x11][..], 0x2F),
        (U16, &[0x0F, 0x00][..], 0x2B),
        (I24, &[7, 8, 9][..], 0x27),
        (U32, &[1, 2, 3, 4][..], 0x23),
    ] {
        let (out, bus) = write(&mut od, addr, data);
        assert_eq!(out.unwrap(), Vec::<u8>::new());
        assert_eq!(od.get(addr), Some(data));
        let [i0, i1] = addr.index.to_le_bytes();
        let mut req = [cmd, i0, i1, addr.sub, 0, 0, 0, 0];
        req[4..4 + data.len()].copy_from_slice(data);
        assert_eq!(
            bus,
            [
                f(0x605, &req),
                f(0x585, &[0x60, i0, i1, addr.sub, 0, 0, 0, 0])
            ]
        );
    }
}

#[test]
fn segmented_read_of_20_bytes() {
    let mut od = dictionary();
    let (out, bus) = read(&mut od, NAME);
    assert_eq!(out.unwrap(), TWENTY);
    assert_eq!(
        bus,
        [
            f(0x605, &[0x40, 0x08, 0x10, 0, 0, 0, 0, 0]),
            f(0x585, &[0x41, 0x08, 0x10, 0, 20, 0, 0, 0]),
            f(0x605, &[0x60, 0, 0, 0, 0, 0, 0, 0]),
            f(0x585, &[0x00, 1, 2, 3, 4, 5, 6, 7]),
            f(0x605, &[0x70, 0, 0, 0, 0, 0, 0, 0]),
            f(0x585, &[0x10, 8, 9, 10, 11, 12, 13, 14]),
            f(0x605, &[0x60, 0, 0, 0, 0, 0, 0, 0]),
            f(0x585, &[0x03, 15, 16, 17, 18, 19, 20, 0]),
        ]
    );
}

#[test]
fn segmented_write_of_20_bytes() {
    let mut od = dictionary();
    let (out, bus) = write(&mut od, DOMAIN, &TWENTY);
    assert_eq!(out.unwrap(), Vec::<u8>::new());
    assert_eq!(od.get(DOMAIN), Some(&TWENTY[..]));
    assert_eq!(
        bus,
        [
            f(0x605, &[0x21, 0x00, 0x2F, 1, 20, 0, 0, 0]),
            f(0x585, &[0x60, 0x00, 0x2F, 1, 0, 0, 0, 0]),
            f(0x605, &[0x00, 1, 2, 3, 4, 5, 6, 7]),
            f(0x585, &[0x20, 0, 0, 0, 0, 0, 0, 0]),
            f(0x605, &[0x10, 8, 9, 10, 11, 12, 13, 14]),
            f(0x585, &[0x30, 0, 0, 0, 0, 0, 0, 0]),
            f(0x605, &[0x03, 15, 16, 17, 18, 19, 20, 0]),
            f(0x585, &[0x20, 0, 0, 0, 0, 0, 0, 0]),
        ]
    );
    // And read back.
    assert_eq!(read(&mut od, DOMAIN).0.unwrap(), TWENTY);
}

#[test]
fn segment_boundaries_and_empty_objects() {
    let mut od = dictionary();
    for len in [5usize, 7, 8, 14, 15, 100, 1000] {
        let data: Vec<u8> = (0..len).map(|i| (i * 7 + 3) as u8).collect();
        assert_eq!(write(&mut od, DOMAIN, &data).0.unwrap(), Vec::<u8>::new());
        assert_eq!(read(&mut od, DOMAIN).0.unwrap(), data, "{len} bytes");
    }
    // An empty object reads as a segmented upload of size 0 with one empty last segment.
    let (out, bus) = read(&mut od, EMPTY);
    assert_eq!(out.unwrap(), Vec::<u8>::new());
    assert_eq!(bus[1], f(0x585, &[0x41, 0x00, 0x2F, 2, 0, 0, 0, 0]));
    assert_eq!(bus[3], f(0x585, &[0x0F, 0, 0, 0, 0, 0, 0, 0]));
}

#[test]
fn dictionary_aborts_reach_the_client() {
    let mut od = dictionary();
    assert_eq!(
        aborted(read(&mut od, ObjectAddr::new(0x6502, 0)).0),
        AbortCode::OBJECT_DOES_NOT_EXIST
    );
    assert_eq!(
        aborted(read(&mut od, ObjectAddr::new(0x1018, 9)).0),
        AbortCode::SUB_INDEX_DOES_NOT_EXIST
    );
    assert_eq!(
        aborted(write(&mut od, RO, &[0, 0, 0, 0]).0),
        AbortCode::WRITE_READ_ONLY
    );
    assert_eq!(
        aborted(read(&mut od, ObjectAddr::new(0x2F01, 0)).0),
        AbortCode::READ_WRITE_ONLY
    );
    assert_eq!(
        aborted(write(&mut od, U16, &[1, 2, 3, 4]).0),
        AbortCode::LENGTH_TOO_HIGH
    );
    assert_eq!(
        aborted(write(&mut od, U32, &[1, 2]).0),
        AbortCode::LENGTH_TOO_LOW
    );
    assert_eq!(od.get(U32), Some(&0x0002_0192u32.to_le_bytes()[..]));
    // A segmented write to a missing object is refused at the initiate, byte-exact.
    let (out, bus) = write(&mut od, ObjectAddr::new(0x3000, 0), &TWENTY);
    assert_eq!(aborted(out), AbortCode::OBJECT_DOES_NOT_EXIST);
    assert_eq!(
        bus,
        [
            f(0x605, &[0x21, 0x00, 0x30, 0, 20, 0, 0, 0]),
            f(0x585, &[0x80, 0x00, 0x30, 0, 0x00, 0x00, 0x02, 0x06]),
        ]
    );
    // The error says what happened.
    let e = read(&mut od, ObjectAddr::new(0x1018, 9))
        .0
        .unwrap_err()
        .error;
    assert_eq!(
        e.to_string(),
        "SDO read of 0x1018:09 on node 5: server aborted with 0x06090011 (sub-index does not exist)"
    );
    assert_eq!(
        (e.op, e.node, e.addr),
        (SdoOp::Read, node(), ObjectAddr::new(0x1018, 9))
    );
}

#[test]
fn server_aborts_unknown_commands_and_stray_segments() {
    let mut od = dictionary();
    let mut server = SdoServer::new(node());
    // Block download initiate (ccs 6): unknown here.
    assert_eq!(
        server.on_frame(&f(0x605, &[0xC6, 0x40, 0x60, 0, 20, 0, 0, 0]), &mut od),
        Some(f(0x585, &[0x80, 0x40, 0x60, 0, 0x01, 0x00, 0x04, 0x05]))
    );
    // ccs 7.
    assert_eq!(
        server.on_frame(&f(0x605, &[0xE0, 0x41, 0x60, 1, 0, 0, 0, 0]), &mut od),
        Some(f(0x585, &[0x80, 0x41, 0x60, 1, 0x01, 0x00, 0x04, 0x05]))
    );
    // Segments without a transfer.
    assert_eq!(
        server.on_frame(&f(0x605, &[0x60, 0, 0, 0, 0, 0, 0, 0]), &mut od),
        Some(f(0x585, &[0x80, 0, 0, 0, 0x01, 0x00, 0x04, 0x05]))
    );
    assert_eq!(
        server.on_frame(&f(0x605, &[0x00, 1, 2, 3, 4, 5, 6, 7]), &mut od),
        Some(f(0x585, &[0x80, 0, 0, 0, 0x01, 0x00, 0x04, 0x05]))
    );
    // Not for this server, or not 8 bytes: no answer.
    assert_eq!(
        server.on_frame(&f(0x606, &[0x40, 0, 0x10, 0, 0, 0, 0, 0]), &mut od),
        None
    );
    assert_eq!(
        server.on_frame(&f(0x605, &[0x40, 0, 0x10, 0]), &mut od),
        None
    );
    assert_eq!(
        server.on_frame(&f(0x585, &[0x40, 0, 0x10, 0, 0, 0, 0, 0]), &mut od),
        None
    );
    // A client abort is not answered.
    assert_eq!(
        server.on_frame(&f(0x605, &[0x80, 0, 0x10, 0, 0, 0, 4, 5]), &mut od),
        None
    );
}

#[test]
fn server_checks_toggle_and_size_of_a_segmented_download() {
    let mut od = dictionary();
    let mut server = SdoServer::new(node());
    let init = f(0x605, &[0x21, 0x00, 0x2F, 1, 10, 0, 0, 0]);
    assert_eq!(
        server.on_frame(&init, &mut od),
        Some(f(0x585, &[0x60, 0x00, 0x2F, 1, 0, 0, 0, 0]))
    );
    // First segment with toggle 1: wrong.
    assert_eq!(
        server.on_frame(&f(0x605, &[0x10, 1, 2, 3, 4, 5, 6, 7]), &mut od),
        Some(f(0x585, &[0x80, 0x00, 0x2F, 1, 0x00, 0x00, 0x03, 0x05]))
    );
    assert!(!server.is_busy());
    // 14 bytes where 10 were announced: too many.
    server.on_frame(&init, &mut od).unwrap();
    server
        .on_frame(&f(0x605, &[0x00, 1, 2, 3, 4, 5, 6, 7]), &mut od)
        .unwrap();
    assert_eq!(
        server.on_frame(&f(0x605, &[0x11, 1, 2, 3, 4, 5, 6, 7]), &mut od),
        Some(f(0x585, &[0x80, 0x00, 0x2F, 1, 0x12, 0x00, 0x07, 0x06]))
    );
    // 8 bytes where 10 were announced: too few.
    server.on_frame(&init, &mut od).unwrap();
    server
        .on_frame(&f(0x605, &[0x00, 1, 2, 3, 4, 5, 6, 7]), &mut od)
        .unwrap();
    assert_eq!(
        server.on_frame(&f(0x605, &[0x1D, 8, 0, 0, 0, 0, 0, 0]), &mut od),
        Some(f(0x585, &[0x80, 0x00, 0x2F, 1, 0x13, 0x00, 0x07, 0x06]))
    );
    assert_eq!(od.get(DOMAIN), Some(&[][..]));
    // An upload segment request in the middle of a download.
    server.on_frame(&init, &mut od).unwrap();
    assert_eq!(
        server.on_frame(&f(0x605, &[0x60, 0, 0, 0, 0, 0, 0, 0]), &mut od),
        Some(f(0x585, &[0x80, 0x00, 0x2F, 1, 0x01, 0x00, 0x04, 0x05]))
    );
    // Too large to accept at all.
    let mut small = SdoServer::new(node()).with_max_download(16);
    assert_eq!(
        small.on_frame(&f(0x605, &[0x21, 0x00, 0x2F, 1, 17, 0, 0, 0]), &mut od),
        Some(f(0x585, &[0x80, 0x00, 0x2F, 1, 0x05, 0x00, 0x04, 0x05]))
    );
    // A client abort in the middle ends the transfer.
    server.on_frame(&init, &mut od).unwrap();
    assert!(server.is_busy());
    assert_eq!(
        server.on_frame(&f(0x605, &[0x80, 0x00, 0x2F, 1, 0, 0, 4, 5]), &mut od),
        None
    );
    assert!(!server.is_busy());
    server.on_frame(&init, &mut od).unwrap();
    server.reset();
    assert!(!server.is_busy());
}

#[test]
fn client_timeout_aborts_with_05040000() {
    let t0 = Instant::now();
    let mut client = SdoClient::new(node(), TIMEOUT);
    assert_eq!(client.check_timeout(t0 + TIMEOUT * 10), None);
    client.read(RO, t0).unwrap();
    assert_eq!(client.current(), Some((SdoOp::Read, RO)));
    assert_eq!(
        client.check_timeout(t0 + TIMEOUT - Duration::from_millis(1)),
        None
    );
    let failure = client.check_timeout(t0 + TIMEOUT).unwrap();
    assert_eq!(failure.error.kind, SdoErrorKind::Timeout(TIMEOUT));
    assert_eq!(
        failure.abort,
        Some(f(0x605, &[0x80, 0x64, 0x60, 0, 0x00, 0x00, 0x04, 0x05]))
    );
    assert_eq!(
        failure.error.to_string(),
        "SDO read of 0x6064:00 on node 5: no response within 500ms"
    );
    assert!(!client.is_busy());
    // The late answer is ignored.
    let late = f(0x585, &[0x43, 0x64, 0x60, 0, 1, 2, 3, 4]);
    assert_eq!(
        client.on_frame(&late, t0 + TIMEOUT * 2),
        SdoClientEvent::Ignored
    );
}

#[test]
fn client_timeout_restarts_with_every_frame_sent() {
    let t0 = Instant::now();
    let step = Duration::from_millis(400);
    let mut client = SdoClient::new(node(), TIMEOUT);
    client.read(NAME, t0).unwrap();
    let resp = f(0x585, &[0x41, 0x08, 0x10, 0, 20, 0, 0, 0]);
    assert!(matches!(
        client.on_frame(&resp, t0 + step),
        SdoClientEvent::Send(_)
    ));
    // 800 ms after the start but 400 ms after the last frame sent: not yet.
    assert_eq!(client.check_timeout(t0 + step * 2), None);
    assert!(client.check_timeout(t0 + step + TIMEOUT).is_some());
    // A timeout that overflows the clock never fires.
    let mut patient = SdoClient::new(node(), Duration::MAX);
    patient.read(NAME, t0).unwrap();
    assert_eq!(
        patient.check_timeout(t0 + Duration::from_secs(1_000_000)),
        None
    );
}

#[test]
fn client_detects_toggle_mismatch_unexpected_responses_and_size_mismatch() {
    let now = Instant::now();
    let mut client = SdoClient::new(node(), TIMEOUT);
    // Toggle mismatch in an upload.
    client.read(NAME, now).unwrap();
    client.on_frame(&f(0x585, &[0x41, 0x08, 0x10, 0, 20, 0, 0, 0]), now);
    let SdoClientEvent::Failed(failure) =
        client.on_frame(&f(0x585, &[0x10, 1, 2, 3, 4, 5, 6, 7]), now)
    else {
        panic!("toggle mismatch not detected");
    };
    assert_eq!(
        failure.error.kind,
        SdoErrorKind::ToggleMismatch { expected: false }
    );
    assert_eq!(
        failure.abort,
        Some(f(0x605, &[0x80, 0x08, 0x10, 0, 0x00, 0x00, 0x03, 0x05]))
    );
    assert!(
        failure
            .error
            .to_string()
            .ends_with("segment response with toggle bit 1, expected 0")
    );

    // Toggle mismatch in a download.
    client.write(DOMAIN, &TWENTY, now).unwrap();
    assert!(matches!(
        client.on_frame(&f(0x585, &[0x60, 0x00, 0x2F, 1, 0, 0, 0, 0]), now),
        SdoClientEvent::Send(_)
    ));
    let ev = client.on_frame(&f(0x585, &[0x30, 0, 0, 0, 0, 0, 0, 0]), now);
    assert!(matches!(
        ev,
        SdoClientEvent::Failed(SdoFailure {
            error: SdoClientError {
                kind: SdoErrorKind::ToggleMismatch { expected: false },
                ..
            },
            ..
        })
    ));

    // A download response to a read.
    client.read(RO, now).unwrap();
    let wrong = f(0x585, &[0x60, 0x64, 0x60, 0, 0, 0, 0, 0]);
    let SdoClientEvent::Failed(failure) = client.on_frame(&wrong, now) else {
        panic!("unexpected response not detected");
    };
    assert_eq!(failure.error.kind, SdoErrorKind::UnexpectedResponse(wrong));
    assert_eq!(
        failure.abort,
        Some(f(0x605, &[0x80, 0x64, 0x60, 0, 0x01, 0x00, 0x04, 0x05]))
    );
    assert_eq!(
        failure.error.to_string(),
        "SDO read of 0x6064:00 on node 5: unexpected response 0x585 [60 64 60 00 00 00 00 00]"
    );

    // The answer for another object.
    client.read(RO, now).unwrap();
    let other = f(0x585, &[0x43, 0x6C, 0x60, 0, 1, 2, 3, 4]);
    assert!(matches!(
        client.on_frame(&other, now),
        SdoClientEvent::Failed(SdoFailure {
            error: SdoClientError {
                kind: SdoErrorKind::UnexpectedResponse(_),
                ..
            },
            ..
        })
    ));

    // A response that is not 8 bytes.
    client.read(RO, now).unwrap();
    assert!(matches!(
        client.on_frame(&f(0x585, &[0x43, 0x64, 0x60]), now),
        SdoClientEvent::Failed(SdoFailure {
            error: SdoClientError {
                kind: SdoErrorKind::UnexpectedResponse(_),
                ..
            },
            ..
        })
    ));

    // 10 announced, 14 delivered.
    client.read(NAME, now).unwrap();
    client.on_frame(&f(0x585, &[0x41, 0x08, 0x10, 0, 10, 0, 0, 0]), now);
    client.on_frame(&f(0x585, &[0x00, 1, 2, 3, 4, 5, 6, 7]), now);
    let SdoClientEvent::Failed(failure) =
        client.on_frame(&f(0x585, &[0x11, 1, 2, 3, 4, 5, 6, 7]), now)
    else {
        panic!("size mismatch not detected");
    };
    assert_eq!(
        failure.error.kind,
        SdoErrorKind::SizeMismatch {
            indicated: 10,
            received: 14
        }
    );
    assert_eq!(
        failure.abort,
        Some(f(0x605, &[0x80, 0x08, 0x10, 0, 0x10, 0x00, 0x07, 0x06]))
    );
    // 10 announced, 8 delivered with the last segment.
    client.read(NAME, now).unwrap();
    client.on_frame(&f(0x585, &[0x41, 0x08, 0x10, 0, 10, 0, 0, 0]), now);
    client.on_frame(&f(0x585, &[0x00, 1, 2, 3, 4, 5, 6, 7]), now);
    assert!(matches!(
        client.on_frame(&f(0x585, &[0x1D, 8, 0, 0, 0, 0, 0, 0]), now),
        SdoClientEvent::Failed(SdoFailure {
            error: SdoClientError {
                kind: SdoErrorKind::SizeMismatch {
                    indicated: 10,
                    received: 8
                },
                ..
            },
            ..
        })
    ));
    // Without a size, any length is fine.
    client.read(NAME, now).unwrap();
    client.on_frame(&f(0x585, &[0x40, 0x08, 0x10, 0, 0, 0, 0, 0]), now);
    assert_eq!(
        client.on_frame(&f(0x585, &[0x0B, 1, 2, 0, 0, 0, 0, 0]), now),
        SdoClientEvent::Finished(vec![1, 2])
    );
    // Too large an upload is refused at the start.
    let mut small = SdoClient::new(node(), TIMEOUT).with_max_upload(8);
    small.read(NAME, now).unwrap();
    let SdoClientEvent::Failed(failure) =
        small.on_frame(&f(0x585, &[0x41, 0x08, 0x10, 0, 20, 0, 0, 0]), now)
    else {
        panic!("too large not refused");
    };
    assert_eq!(
        failure.error.kind,
        SdoErrorKind::TooLarge { size: 20, max: 8 }
    );
    assert_eq!(
        failure.abort,
        Some(f(0x605, &[0x80, 0x08, 0x10, 0, 0x05, 0x00, 0x04, 0x05]))
    );
}

#[test]
fn client_refuses_what_it_cannot_do_and_ignores_foreign_frames() {
    let now = Instant::now();
    let mut client = SdoClient::new(node(), TIMEOUT);
    let e = client.write(U8, &[], now).unwrap_err();
    assert_eq!(e.kind, SdoErrorKind::EmptyWrite);
    assert_eq!(e.op, SdoOp::Write);
    client.read(U8, now).unwrap();
    let e = client.read(U16, now).unwrap_err();
    assert_eq!(e.kind, SdoErrorKind::Busy { running: U8 });
    assert_eq!(
        e.to_string(),
        "SDO read of 0x6040:00 on node 5: the client is busy with 0x1001:00"
    );
    assert!(client.write(U16, &[1], now).is_err());
    // Other nodes' responses and requests are not this client's business.
    let reply = f(0x586, &[0x4F, 0x01, 0x10, 0, 1, 0, 0, 0]);
    assert_eq!(client.on_frame(&reply, now), SdoClientEvent::Ignored);
    let request = f(0x605, &[0x4F, 0x01, 0x10, 0, 1, 0, 0, 0]);
    assert_eq!(client.on_frame(&request, now), SdoClientEvent::Ignored);
    assert!(client.is_busy());
    // Cancelling sends an abort with the code given.
    assert_eq!(
        client.abort(AbortCode::GENERAL_ERROR),
        Some(f(0x605, &[0x80, 0x01, 0x10, 0, 0, 0, 0, 0x08]))
    );
    assert_eq!(client.abort(AbortCode::GENERAL_ERROR), None);
    assert_eq!(client.node(), node());
    assert_eq!(client.timeout(), TIMEOUT);
    // A server abort has no abort to send back.
    client.read(U8, now).unwrap();
    let ev = client.on_frame(
        &f(0x585, &[0x80, 0x01, 0x10, 0, 0x22, 0x00, 0x00, 0x08]),
        now,
    );
    assert_eq!(
        ev,
        SdoClientEvent::Failed(SdoFailure {
            error: SdoClientError {
                node: node(),
                addr: U8,
                op: SdoOp::Read,
                kind: SdoErrorKind::Aborted(AbortCode::NOT_IN_DEVICE_STATE),
            },
            abort: None,
        })
    );
}

#[test]
fn a_new_initiate_abandons_a_stuck_server_transfer() {
    let mut od = dictionary();
    let mut server = SdoServer::new(node());
    server
        .on_frame(&f(0x605, &[0x40, 0x08, 0x10, 0, 0, 0, 0, 0]), &mut od)
        .unwrap();
    assert!(server.is_busy());
    assert_eq!(
        server.on_frame(&f(0x605, &[0x40, 0x01, 0x10, 0, 0, 0, 0, 0]), &mut od),
        Some(f(0x585, &[0x4F, 0x01, 0x10, 0, 0, 0, 0, 0]))
    );
    assert!(!server.is_busy());
}

proptest! {
    #[test]
    fn random_length_transfers_round_trip(data in proptest::collection::vec(any::<u8>(), 1..200)) {
        let mut od = dictionary();
        prop_assert_eq!(write(&mut od, DOMAIN, &data).0.unwrap(), Vec::<u8>::new());
        prop_assert_eq!(read(&mut od, DOMAIN).0.unwrap(), data);
    }

    #[test]
    fn client_fed_random_frames_never_panics(
        frames in proptest::collection::vec(
            (prop_oneof![Just(0x585u16), Just(0x605), 0u16..=0x7FF],
             proptest::collection::vec(any::<u8>(), 0..=8)),
            0..60),
        start_with_write in any::<bool>(),
    ) {
        let t0 = Instant::now();
        let mut client = SdoClient::new(node(), TIMEOUT).with_max_upload(64);
        let mut now = t0;
        for (i, (id, data)) in frames.into_iter().enumerate() {
            if !client.is_busy() {
                if start_with_write ^ (i % 2 == 0) {
                    client.write(DOMAIN, &TWENTY, now).unwrap();
                } else {
                    client.read(DOMAIN, now).unwrap();
                }
            }
            let _ = client.on_frame(&CanFrame::new(id, &data).unwrap(), now);
            now += Duration::from_millis(100);
            let _ = client.check_timeout(now);
        }
    }

    #[test]
    fn server_fed_random_frames_never_panics(
        frames in proptest::collection::vec(
            (prop_oneof![Just(0x605u16), 0u16..=0x7FF],
             proptest::collection::vec(any::<u8>(), 0..=8)),
            0..60),
    ) {
        let mut od = dictionary();
        let mut server = SdoServer::new(node()).with_max_download(64);
        for (id, data) in frames {
            if let Some(reply) = server.on_frame(&CanFrame::new(id, &data).unwrap(), &mut od) {
                prop_assert_eq!(reply.id(), 0x585);
                prop_assert!(SdoResponse::from_frame(&reply).is_ok());
            }
        }
    }

    #[test]
    fn server_fed_random_segment_sequences_never_panics(
        commands in proptest::collection::vec((any::<u8>(), any::<[u8; 7]>()), 0..40),
    ) {
        // Mostly segments after an initiate, to reach deep states.
        let mut od = dictionary();
        let mut server = SdoServer::new(node()).with_max_download(64);
        server.on_frame(&f(0x605, &[0x20, 0x00, 0x2F, 1, 0, 0, 0, 0]), &mut od);
        for (cmd, rest) in commands {
            let mut d = [cmd & 0x7F; 8];
            d[1..].copy_from_slice(&rest);
            let _ = server.on_frame(&f(0x605, &d), &mut od);
        }
    }
}
