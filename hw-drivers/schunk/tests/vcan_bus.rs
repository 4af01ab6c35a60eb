//! SocketCAN on a real (virtual) bus: frames between two sockets on vcan0. Runs where
//! `AUTODIDACT_VCAN` names an up vcan interface (`scripts/hil` sets it, directly or inside
//! the vcan VM); skips with a message otherwise.

use std::time::Duration;

use schunk::bus::socketcan::SocketCanBus;
use schunk::bus::{CanBus, Received};
use schunk::frame::CanFrame;

fn vcan() -> Option<String> {
    match std::env::var("AUTODIDACT_VCAN") {
        Ok(i) if !i.is_empty() => Some(i),
        _ => {
            eprintln!("skipping: AUTODIDACT_VCAN is not set (run scripts/hil)");
            None
        }
    }
}

#[test]
fn frames_cross_a_vcan_bus_between_two_sockets() {
    let Some(iface) = vcan() else {
        return;
    };
    let a = SocketCanBus::open(&iface).unwrap();
    let b = SocketCanBus::open(&iface).unwrap();
    for i in 0..100u8 {
        a.send(&CanFrame::new(0x600 + (i as u16 % 127), &[0x40, i, 0x60, 0]).unwrap())
            .unwrap();
    }
    for i in 0..100u8 {
        match b.recv(Duration::from_secs(2)).unwrap() {
            Received::Frame(f) => {
                assert_eq!(f.id(), 0x600 + (i as u16 % 127));
                assert_eq!(f.data(), &[0x40, i, 0x60, 0]);
            }
            other => panic!("frame {i}: {other:?}"),
        }
    }
    // A socket does not hear its own frames (no loopback to the sender).
    assert_eq!(
        a.recv(Duration::from_millis(50)).unwrap(),
        Received::Timeout
    );
    assert!(matches!(
        SocketCanBus::open("vcan77"),
        Err(schunk::bus::BusError::NoSuchInterface { .. })
    ));
}
