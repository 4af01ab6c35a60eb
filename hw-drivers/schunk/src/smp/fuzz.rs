//! Property tests: nothing panics on arbitrary frames or bytes, and typed messages
//! round-trip through bytes, frames and the reassembler.

use proptest::collection::vec;
use proptest::prelude::*;

use super::*;
use crate::frame::CanFrame;

fn any_frame() -> impl Strategy<Value = CanFrame> {
    (0u16..=0x7FF, vec(any::<u8>(), 0..=8)).prop_map(|(id, d)| CanFrame::new(id, &d).unwrap())
}

/// Frames that look like SMP fragments: few ids, markers and counts in plausible ranges.
fn fragmentish_frame() -> impl Strategy<Value = CanFrame> {
    let id = prop_oneof![Just(0x50Cu16), Just(0x70C), Just(0x30C), Just(0x70B)];
    let marker = prop_oneof![Just(0x84u8), Just(0x85), Just(0x86), any::<u8>()];
    (id, 0u8..=20, marker, vec(any::<u8>(), 0..=6)).prop_map(|(id, count, marker, rest)| {
        let mut d = vec![count, marker];
        d.extend(rest);
        CanFrame::new(id, &d).unwrap()
    })
}

fn decode_everything(m: &Message) {
    let _ = Request::decode(m.bytes()).map(|r| r.encode());
    for mode in [0u8, 1, 2, 3, 4, 5, 6, 7, 0xFF] {
        let _ = Reply::decode(m.bytes(), StateMode(mode)).map(|r| r.encode());
    }
    let _ = format!("{m:?}");
}

fn feed(frames: &[CanFrame]) {
    let mut r = Reassembler::new();
    for f in frames {
        match r.push(f) {
            Ok(Some(m)) => {
                assert!(!m.bytes().is_empty());
                assert_eq!(m.id().can_id(), f.id());
                decode_everything(&m);
            }
            Ok(None) => assert!(r.is_pending(SmpId::from_can_id(f.id()).unwrap())),
            Err(e) => {
                let _ = (e.to_string(), e.code(), e.command(), e.id());
            }
        }
    }
}

fn finite() -> impl Strategy<Value = f32> {
    any::<f32>().prop_filter("finite", |f| f.is_finite())
}

fn opt_tail() -> impl Strategy<Value = [Option<f32>; 4]> {
    (0usize..=4, [finite(), finite(), finite(), finite()])
        .prop_map(|(n, v)| std::array::from_fn(|i| (i < n).then_some(v[i])))
}

fn move_pos() -> impl Strategy<Value = MovePos> {
    (finite(), opt_tail()).prop_map(
        |(position, [velocity, acceleration, current, jerk])| MovePos {
            position,
            velocity,
            acceleration,
            current,
            jerk,
        },
    )
}

fn move_pos_time() -> impl Strategy<Value = MovePosTime> {
    (finite(), opt_tail()).prop_map(|(position, [velocity, acceleration, current, time])| {
        MovePosTime {
            position,
            velocity,
            acceleration,
            current,
            time,
        }
    })
}

fn config_value() -> impl Strategy<Value = ConfigValue> {
    use ConfigValue as V;
    prop_oneof![
        any::<u8>().prop_map(V::ModuleId),
        any::<u8>().prop_map(V::GroupId),
        any::<u16>().prop_map(V::SerialBaudrate),
        any::<u16>().prop_map(V::CanBaudrate),
        any::<u8>().prop_map(|b| V::CommunicationMode(CommunicationMode::from_u8(b))),
        any::<u8>().prop_map(|b| V::UnitSystem(UnitSystem::from_u8(b))),
        finite().prop_map(V::SoftHigh),
        finite().prop_map(V::SoftLow),
        finite().prop_map(V::MaxVelocity),
        finite().prop_map(V::MaxAcceleration),
        finite().prop_map(V::MaxCurrent),
        finite().prop_map(V::NomCurrent),
        finite().prop_map(V::MaxJerk),
        any::<u16>().prop_map(V::OffsetPhaseA),
        any::<u16>().prop_map(V::OffsetPhaseB),
        any::<u16>().prop_map(V::DataCrc),
        finite().prop_map(V::ReferenceOffset),
        any::<u32>().prop_map(V::SerialNumber),
        any::<u32>().prop_map(V::OrderNumber),
        finite().prop_map(V::GearRatio),
        vec(any::<u8>(), 1..=100).prop_map(V::Eeprom),
        (
            any::<u8>().prop_filter("unknown sub", |s| !ConfigParam::is_known(*s)),
            vec(any::<u8>(), 1..=42)
        )
            .prop_map(|(sub, bytes)| V::Other { sub, bytes }),
    ]
}

fn pattern() -> impl Strategy<Value = TestPattern> {
    ([finite(), finite()], any::<[i32; 2]>(), any::<[i16; 2]>()).prop_map(
        |(floats, ints, shorts)| TestPattern {
            floats,
            ints,
            shorts,
        },
    )
}

fn request() -> impl Strategy<Value = Request> {
    use Request as R;
    prop_oneof![
        proptest::option::of(any::<u8>().prop_map(ConfigParam::from_sub)).prop_map(R::GetConfig),
        config_value().prop_map(R::SetConfig),
        Just(R::Ack),
        Just(R::EmergencyStop),
        Just(R::Stop),
        Just(R::Reference),
        proptest::option::of(
            (finite(), any::<u8>()).prop_map(|(period, m)| StateRequest {
                period,
                mode: StateMode(m)
            })
        )
        .prop_map(R::GetState),
        Just(R::GetDetailedErrorInfo),
        finite().prop_map(R::SetTargetVel),
        finite().prop_map(R::SetTargetAcc),
        finite().prop_map(R::SetTargetJerk),
        finite().prop_map(R::SetTargetCur),
        finite().prop_map(R::SetTargetTime),
        move_pos().prop_map(R::MovePos),
        move_pos().prop_map(R::MovePosRel),
        move_pos_time().prop_map(R::MovePosTime),
        move_pos_time().prop_map(R::MovePosTimeRel),
        (finite(), proptest::option::of(finite()))
            .prop_map(|(velocity, current)| R::MoveVel { velocity, current }),
        Just(R::Reboot),
        vec(any::<u8>(), 0..=20).prop_map(|password| R::ChangeUser { password }),
        Just(R::CheckMcPcCommunication),
        pattern().prop_map(R::CheckPcMcCommunication),
        Just(R::ToggleImpulseMessage),
        (
            any::<u8>().prop_filter("undecoded", |c| !Request::is_decoded(*c)
                && !(FRAG_START..=FRAG_END).contains(c)),
            vec(any::<u8>(), 0..=30)
        )
            .prop_map(|(command, params)| R::Unknown { command, params }),
    ]
}

fn state() -> impl Strategy<Value = State> {
    (
        proptest::option::of(finite()),
        proptest::option::of(finite()),
        proptest::option::of(finite()),
        any::<u8>(),
        any::<u8>(),
    )
        .prop_map(|(position, velocity, current, s, e)| State {
            position,
            velocity,
            current,
            state: StateByte(s),
            error: Code(e),
        })
}

fn severity() -> impl Strategy<Value = Severity> {
    prop_oneof![
        Just(Severity::Error),
        Just(Severity::Warning),
        Just(Severity::Info)
    ]
}

fn reply() -> impl Strategy<Value = Reply> {
    use Reply as R;
    let ok_cmd = any::<u8>().prop_filter("OK command", |c| R::Ok(*c).encode().is_ok());
    let move_cmd = prop_oneof![Just(0xB0u8), Just(0xB1), Just(0xB8), Just(0xB9)];
    let module_info = (
        any::<[u8; 8]>().prop_filter("type not a sub", |t| !ConfigParam::is_known(t[0])),
        any::<u32>(),
        any::<[u16; 3]>(),
        vec(any::<u8>(), 26),
    )
        .prop_map(|(module_type, order_number, [fw, proto, hw], tail)| {
            let mut firmware_date = [0u8; 21];
            firmware_date.copy_from_slice(&tail[..21]);
            let mut reserved = [0u8; 5];
            reserved.copy_from_slice(&tail[21..]);
            R::ModuleInfo(ModuleInfo {
                module_type,
                order_number,
                firmware_version: fw,
                protocol_version: proto,
                hardware_version: hw,
                firmware_date,
                reserved,
            })
        });
    prop_oneof![
        ok_cmd.prop_map(R::Ok),
        config_value().prop_map(R::Config),
        module_info,
        any::<u8>().prop_map(|s| R::ConfigSet(ConfigParam::from_sub(s))),
        (move_cmd, finite()).prop_map(|(command, seconds)| R::MoveTime { command, seconds }),
        state().prop_map(R::State),
        (severity(), any::<u8>(), finite()).prop_map(|(severity, c, data)| R::DetailedError(
            DetailedError {
                severity,
                code: Code(c),
                data
            }
        )),
        any::<u8>().prop_map(|u| R::UserChanged(User::from_u8(u))),
        pattern().prop_map(R::McPcPattern),
        any::<u8>().prop_map(R::PcMcChecked),
        any::<bool>().prop_map(R::ImpulseMessages),
        (
            any::<u8>().prop_filter("not a marker or spontaneous", |c| !(0x84..=0x8A)
                .contains(c)),
            any::<u8>()
        )
            .prop_map(|(command, c)| R::Refused {
                command,
                code: Code(c)
            }),
        (severity(), any::<u8>()).prop_map(|(severity, c)| R::Spontaneous {
            severity,
            code: Code(c)
        }),
        finite().prop_map(R::PositionReached),
        finite().prop_map(R::MoveBlocked),
        (
            any::<u8>().prop_filter("undecoded", |c| !Reply::is_decoded(*c)
                && !(FRAG_START..=FRAG_END).contains(c)),
            vec(any::<u8>(), 0..=30).prop_filter("not one byte", |p| p.len() != 1)
        )
            .prop_map(|(command, params)| R::Unknown { command, params }),
    ]
}

/// Frames of `bytes` on `channel`, reassembled into one message.
fn through_frames(channel: Channel, module: u8, bytes: &[u8]) -> Message {
    let frames = encode(module, channel, bytes).unwrap();
    let mut r = Reassembler::new();
    let mut out = None;
    for f in &frames {
        out = r.push(f).unwrap();
    }
    out.unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn arbitrary_frames_never_panic(frames in vec(any_frame(), 0..40)) {
        feed(&frames);
    }

    #[test]
    fn arbitrary_fragment_sequences_never_panic(frames in vec(fragmentish_frame(), 0..40)) {
        feed(&frames);
    }

    #[test]
    fn arbitrary_messages_decode_and_reencode_to_the_same_bytes(
        bytes in vec(any::<u8>(), 0..=60),
        mode in any::<u8>(),
    ) {
        if let Ok(r) = Request::decode(&bytes) {
            prop_assert_eq!(r.encode(), Ok(bytes.clone()));
        }
        if let Ok(r) = Reply::decode(&bytes, StateMode(mode)) {
            prop_assert_eq!(r.encode(), Ok(bytes.clone()));
        }
    }

    #[test]
    fn messages_survive_fragmentation(
        bytes in vec(any::<u8>(), 1..=MAX_MESSAGE_LEN),
        module in any::<u8>(),
        ch in 0..3usize,
    ) {
        let channel = [Channel::Command, Channel::Reply, Channel::Error][ch];
        prop_assume!(!(FRAG_START..=FRAG_END).contains(&bytes[0]));
        let m = through_frames(channel, module, &bytes);
        prop_assert_eq!(m.bytes(), &bytes[..]);
        prop_assert_eq!(m.id(), SmpId::new(channel, module));
    }

    #[test]
    fn requests_round_trip(req in request(), module in any::<u8>()) {
        let bytes = req.encode().unwrap();
        prop_assert_eq!(Request::decode(&bytes), Ok(req.clone()));
        let frames = req.to_frames(module).unwrap();
        prop_assert!(frames.iter().all(|f| f.id() == 0x500 + u16::from(module)));
        let m = through_frames(Channel::Command, module, &bytes);
        prop_assert_eq!(m.request(), Ok(req));
    }

    #[test]
    fn replies_round_trip(rep in reply(), module in any::<u8>()) {
        let bytes = rep.encode().unwrap();
        let mode = match &rep {
            Reply::State(s) => s.mode(),
            _ => StateMode::ALL,
        };
        prop_assert_eq!(Reply::decode(&bytes, mode), Ok(rep.clone()));
        let m = through_frames(rep.channel(), module, &bytes);
        prop_assert_eq!(m.reply(mode), Ok(rep.clone()));
        // Accepted on the other module channel too.
        let other = if rep.channel() == Channel::Error { Channel::Reply } else { Channel::Error };
        prop_assert_eq!(through_frames(other, module, &bytes).reply(mode), Ok(rep));
    }
}
