//! In-process tests of the cloud ports over real iceoryx2 shared memory. Each test has its own
//! prefix, so they run in parallel without seeing each other.

use std::time::Duration;

use shared_types::config::TransportConfig;
use shared_types::{CloudHeader, FrameId, PointXYZRGB, StageId};
use transport::{
    CloudPublisher, CloudPublisherOptions, CloudSubscriber, Delivery, Recv, Transport,
    TransportError,
};

fn config(test: &str, max_points: u32) -> TransportConfig {
    let mut c = TransportConfig {
        prefix: format!("adt_t_{test}_{}_", std::process::id()),
        iceoryx2_config: Some(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/iceoryx2.toml"),
        ),
        ..Default::default()
    };
    c.clouds.max_points = max_points;
    c
}

fn options(delivery: Delivery) -> CloudPublisherOptions {
    CloudPublisherOptions {
        delivery,
        stage: StageId::Capture,
        max_points: None,
    }
}

fn point(i: usize) -> PointXYZRGB {
    if i % 7 == 3 {
        PointXYZRGB::INVALID
    } else {
        PointXYZRGB::new(i as f32 * 0.001, -(i as f32), 1.5, i as u32)
    }
}

#[test]
fn published_cloud_arrives_identical_with_header_and_stamp() {
    let cfg = config("roundtrip", 64 * 48);
    let t = Transport::open("pub", &cfg).unwrap();
    let mut publisher =
        CloudPublisher::<CloudHeader>::new(&t, "camera/points", options(Delivery::Latest)).unwrap();
    let sub =
        CloudSubscriber::<CloudHeader>::new(&t, "camera/points", Duration::from_secs(1)).unwrap();

    for round in 0..3u64 {
        let mut loan = publisher.loan(64 * 48).unwrap();
        *loan.header_mut() = CloudHeader {
            capture_stamp_ns: 1000 + round,
            frame_id: FrameId::CameraOptical as u32,
            width: 64,
            height: 48,
            ..Default::default()
        };
        let report = publisher.send(loan.write_from_fn(point)).unwrap();
        assert_eq!(report.sequence, round);
        assert_eq!(report.subscribers, 1);

        let Recv::Data(cloud) = sub.recv_timeout(Duration::from_secs(5)).unwrap() else {
            panic!("no cloud in round {round}");
        };
        let h = cloud.header();
        assert_eq!(h.sequence, round);
        assert_eq!(h.capture_stamp_ns, 1000 + round);
        assert_eq!((h.width, h.height), (64, 48));
        assert_eq!(h.frame(), Some(FrameId::CameraOptical));
        let stamp = h.stamps.get(StageId::Capture).expect("capture stamp");
        assert!(stamp.out_ns >= stamp.in_ns && stamp.in_ns > 0);
        assert!(cloud.received_ns() >= stamp.out_ns);
        assert_eq!(cloud.points().len(), 64 * 48);
        assert!(
            cloud
                .points()
                .iter()
                .enumerate()
                .all(|(i, p)| p.bits_eq(&point(i)))
        );
    }
}

#[test]
fn oversize_cloud_is_refused_with_size_and_limit() {
    let cfg = config("oversize", 1000);
    let t = Transport::open("pub", &cfg).unwrap();
    let mut publisher =
        CloudPublisher::<CloudHeader>::new(&t, "camera/points", options(Delivery::Latest)).unwrap();
    let big = vec![PointXYZRGB::new(0.0, 0.0, 1.0, 0); 1001];
    let err = publisher
        .publish(
            CloudHeader {
                width: 1001,
                ..Default::default()
            },
            &big,
        )
        .unwrap_err();
    assert!(
        matches!(
            err,
            TransportError::CapacityExceeded {
                points: 1001,
                capacity: 1000,
                ..
            }
        ),
        "{err}"
    );
    let msg = err.to_string();
    assert!(msg.starts_with("camera/points: cloud of 1001 points exceeds the capacity of 1000"));
    assert!(msg.contains("clouds.max_points"));
    // Refusing did not consume a sequence number or break the publisher.
    assert_eq!(publisher.next_sequence(), 0);
    let ok = publisher
        .publish(
            CloudHeader {
                width: 1000,
                ..Default::default()
            },
            &big[..1000],
        )
        .unwrap();
    assert_eq!(ok.sequence, 0);
}

#[test]
fn header_layout_that_disagrees_with_the_payload_is_not_sent() {
    let cfg = config("layout", 100);
    let t = Transport::open("pub", &cfg).unwrap();
    let mut publisher =
        CloudPublisher::<CloudHeader>::new(&t, "camera/points", options(Delivery::Latest)).unwrap();
    let pts = vec![PointXYZRGB::new(0.0, 0.0, 1.0, 0); 50];
    let err = publisher
        .publish(
            CloudHeader {
                width: 10,
                height: 10,
                ..Default::default()
            },
            &pts,
        )
        .unwrap_err();
    assert!(
        err.to_string()
            .contains("10×10 = 100 points, payload has 50"),
        "{err}"
    );
}

#[test]
fn lossless_delivery_loses_nothing_to_a_slow_subscriber() {
    let cfg = config("lossless", 1000);
    let t = Transport::open("pub", &cfg).unwrap();
    let mut publisher =
        CloudPublisher::<CloudHeader>::new(&t, "camera/points", options(Delivery::Lossless))
            .unwrap();
    let prefix_cfg = cfg.clone();
    let consumer = std::thread::spawn(move || {
        let t = Transport::open("sub", &prefix_cfg).unwrap();
        let sub = CloudSubscriber::<CloudHeader>::new(&t, "camera/points", Duration::from_secs(5))
            .unwrap();
        let mut seen = Vec::new();
        while seen.len() < 40 {
            match sub.recv_timeout(Duration::from_secs(10)).unwrap() {
                Recv::Data(c) => {
                    seen.push((c.header().sequence, c.points()[0].rgb));
                    // Slower than the publisher: its buffer of 2 fills up.
                    std::thread::sleep(Duration::from_millis(2));
                }
                other => panic!("after {} clouds: {other:?}", seen.len()),
            }
        }
        seen
    });
    publisher
        .wait_for_subscribers(1, Duration::from_secs(10))
        .unwrap();
    for i in 0..40u32 {
        let pts = vec![PointXYZRGB::new(0.0, 0.0, 1.0, i); 1000];
        publisher
            .publish(
                CloudHeader {
                    width: 1000,
                    ..Default::default()
                },
                &pts,
            )
            .unwrap();
    }
    let seen = consumer.join().unwrap();
    let expected: Vec<(u64, u32)> = (0..40).map(|i| (i as u64, i)).collect();
    assert_eq!(seen, expected);
}

#[test]
fn waiting_without_a_cloud_times_out() {
    let cfg = config("timeout", 100);
    let t = Transport::open("pub", &cfg).unwrap();
    let _publisher =
        CloudPublisher::<CloudHeader>::new(&t, "camera/points", options(Delivery::Latest)).unwrap();
    let sub =
        CloudSubscriber::<CloudHeader>::new(&t, "camera/points", Duration::from_secs(1)).unwrap();
    assert!(matches!(
        sub.recv_timeout(Duration::from_millis(30)).unwrap(),
        Recv::Timeout
    ));
}

#[test]
fn subscriber_to_a_missing_service_reports_it() {
    let cfg = config("missing", 100);
    let t = Transport::open("sub", &cfg).unwrap();
    let err = CloudSubscriber::<CloudHeader>::new(&t, "camera/points", Duration::from_millis(50))
        .err()
        .expect("no publisher exists");
    assert!(matches!(err, TransportError::NotAvailable { .. }), "{err}");
    assert!(err.to_string().starts_with("camera/points: no publisher"));
}

#[test]
fn subscriber_of_another_header_type_is_refused() {
    let cfg = config("types", 100);
    let t = Transport::open("pub", &cfg).unwrap();
    let _publisher =
        CloudPublisher::<CloudHeader>::new(&t, "camera/points", options(Delivery::Latest)).unwrap();
    let err = CloudSubscriber::<shared_types::msg::tracked::TrackedHeader>::new(
        &t,
        "camera/points",
        Duration::from_millis(50),
    )
    .err()
    .expect("types differ");
    assert!(err.to_string().contains("IncompatibleTypes"), "{err}");
}

#[test]
fn shipped_iceoryx2_config_loads_and_a_broken_one_is_named() {
    let cfg = config("cfgfile", 100);
    assert!(transport::iceoryx2_config(&cfg).is_ok());

    let dir = std::env::temp_dir().join(format!("adt_iox_cfg_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("iceoryx2.toml");
    std::fs::write(&bad, "[global\nprefix = 3").unwrap();
    let broken = TransportConfig {
        iceoryx2_config: Some(bad.clone()),
        ..cfg.clone()
    };
    let err = transport::iceoryx2_config(&broken).unwrap_err().to_string();
    assert!(err.contains(&bad.display().to_string()), "{err}");
    let missing = TransportConfig {
        iceoryx2_config: Some(dir.join("nope.toml")),
        ..cfg
    };
    let err = transport::iceoryx2_config(&missing)
        .unwrap_err()
        .to_string();
    assert!(err.contains("nope.toml: no such file"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn shipped_transport_config_is_valid() {
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/transport.toml");
    let c = transport::load_config(&file, None).unwrap();
    assert_eq!(c.clouds.max_points, 307_200);
    assert!(c.iceoryx2_config.unwrap().is_file());
    let err = transport::load_config(&file, Some("bad/prefix")).unwrap_err();
    assert!(err.to_string().contains("prefix"), "{err}");
}
