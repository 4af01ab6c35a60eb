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

#[test]
fn label_image_arrives_with_its_truth_header_and_a_wrong_layout_is_refused() {
    use shared_types::msg::truth::{TruthHeader, TruthObject};
    use transport::{LabelPublisher, LabelSubscriber};
    let t = Transport::open("sim", &config("labels")).unwrap();
    let mut publisher = LabelPublisher::new(&t, "sim/truth", 64 * 48).unwrap();
    let sub = LabelSubscriber::new(&t, "sim/truth", Duration::from_secs(1)).unwrap();
    let mut header = TruthHeader::new(9, 0, 64, 48);
    header.push(TruthObject {
        label: 1,
        held: 1,
        ..Default::default()
    });
    let labels: Vec<u16> = (0..64 * 48).map(|i| (i % 3) as u16).collect();
    publisher.publish(header, &labels).unwrap();
    let Recv::Data(got) = sub.recv_timeout(Duration::from_secs(5)).unwrap() else {
        panic!("no labels");
    };
    assert_eq!(got.header().cloud_sequence, 9);
    assert_eq!(got.header().objects()[0].held, 1);
    assert_eq!(got.labels(), &labels[..]);
    let err = publisher
        .publish(TruthHeader::new(9, 0, 10, 10), &labels[..50])
        .unwrap_err();
    assert!(
        err.to_string().contains("10×10 labels, payload has 50"),
        "{err}"
    );
    let err = publisher
        .publish(header, &vec![0; 64 * 48 + 1])
        .unwrap_err();
    assert!(
        matches!(err, TransportError::CapacityExceeded { .. }),
        "{err}"
    );
}

#[test]
fn a_request_gets_its_response_and_without_a_server_the_client_says_so() {
    use shared_types::msg::arm::{ArmGoal, ArmGoalReply};
    use transport::{RequestClient, RequestServer};
    let cfg = config("request");
    let t = Transport::open("client", &cfg).unwrap();
    let client = RequestClient::<ArmGoal, ArmGoalReply>::new(&t, "arm/goal").unwrap();
    // No server yet: a clear error after the timeout, naming the service.
    let e = client
        .request(ArmGoal::default(), Duration::from_millis(150))
        .unwrap_err();
    assert!(
        matches!(e, TransportError::NoResponse { servers: 0, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("arm/goal"), "{e}");
    // A server in another thread (its own node) answering with the goal id doubled.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let s = stop.clone();
    let server = std::thread::spawn(move || {
        let t = Transport::open("server", &cfg).unwrap();
        let server = RequestServer::<ArmGoal, ArmGoalReply>::new(&t, "arm/goal").unwrap();
        let mut served = 0;
        while !s.load(std::sync::atomic::Ordering::Relaxed) {
            served += server
                .serve(|g| ArmGoalReply {
                    goal_id: g.goal_id * 2,
                    accepted: 1,
                    ..Default::default()
                })
                .unwrap();
            std::thread::sleep(Duration::from_millis(1));
        }
        served
    });
    for id in 1..=3u64 {
        let r = client
            .request(
                ArmGoal {
                    goal_id: id,
                    ..Default::default()
                },
                Duration::from_secs(5),
            )
            .unwrap();
        assert_eq!((r.goal_id, r.accepted), (2 * id, 1));
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    assert!(server.join().unwrap() >= 3);
}
