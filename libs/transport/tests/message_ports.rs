//! Fixed-size message ports over real shared memory.

use std::time::Duration;

use shared_types::config::TransportConfig;
use shared_types::msg::arm::{ArmPhase, ArmState};
use shared_types::msg::grasp::{GraspResult, GraspVerdict};
use transport::{MessagePublisher, MessageSubscriber, Recv, Transport, TransportError};

fn config(test: &str) -> TransportConfig {
    TransportConfig {
        prefix: format!("adt_m_{test}_{}_", std::process::id()),
        iceoryx2_config: Some(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/iceoryx2.toml"),
        ),
        ..Default::default()
    }
}

#[test]
fn grasp_result_arrives_as_sent() {
    let t = Transport::open("grasp", &config("grasp")).unwrap();
    let mut publisher = MessagePublisher::<GraspResult>::new(&t, "grasp/pose").unwrap();
    let sub =
        MessageSubscriber::<GraspResult>::new(&t, "grasp/pose", Duration::from_secs(1)).unwrap();
    let sent = GraspResult {
        verdict: GraspVerdict::Valid as u32,
        quality: 0.8,
        tcp_position_m: [0.5, 0.1, 0.9],
        ..Default::default()
    };
    let report = publisher.send(sent).unwrap();
    assert_eq!((report.sequence, report.subscribers), (0, 1));
    let Recv::Data(got) = sub.recv_timeout(Duration::from_secs(5)).unwrap() else {
        panic!("no grasp");
    };
    assert_eq!(got.message, sent);
    assert!(got.received_ns > 0);
    assert!(matches!(
        sub.recv_timeout(Duration::from_millis(20)).unwrap(),
        Recv::Timeout
    ));
}

#[test]
fn latest_skips_to_the_newest_state() {
    let t = Transport::open("arm", &config("latest")).unwrap();
    let mut publisher = MessagePublisher::<ArmState>::new(&t, "arm/state").unwrap();
    let sub = MessageSubscriber::<ArmState>::new(&t, "arm/state", Duration::from_secs(1)).unwrap();
    for (i, phase) in [ArmPhase::Idle, ArmPhase::AboveObject, ArmPhase::Descend]
        .into_iter()
        .enumerate()
    {
        publisher
            .send(ArmState {
                sequence: i as u64,
                phase: phase as u32,
                ..Default::default()
            })
            .unwrap();
    }
    let latest = sub.latest().unwrap().expect("a state");
    assert_eq!(latest.message.phase(), Some(ArmPhase::Descend));
    assert!(sub.latest().unwrap().is_none());
}

#[test]
fn message_subscriber_of_another_type_is_refused() {
    let t = Transport::open("arm", &config("msgtypes")).unwrap();
    let _publisher = MessagePublisher::<ArmState>::new(&t, "arm/state").unwrap();
    let err = MessageSubscriber::<GraspResult>::new(&t, "arm/state", Duration::from_millis(50))
        .err()
        .expect("types differ");
    assert!(matches!(err, TransportError::Service { .. }), "{err}");
    assert!(
        err.to_string()
            .starts_with("arm/state: cannot open the message service"),
        "{err}"
    );
}
