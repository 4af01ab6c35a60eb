//! Byte-exact golden tests: the reference exchanges of hardware reference 1.2.11, the
//! fragmentation examples of 1.2.3, negative replies and spontaneous messages (1.2.5).

use super::*;
use crate::frame::CanFrame;

const MODULE: u8 = 12;

fn frame(id: u16, data: &[u8]) -> CanFrame {
    CanFrame::new(id, data).unwrap()
}

/// Reassembles `frames`, expecting exactly one message at the end.
fn reassemble(frames: &[CanFrame]) -> Message {
    let mut r = Reassembler::new();
    let (last, init) = frames.split_last().expect("frames");
    for f in init {
        assert_eq!(r.push(f), Ok(None), "{f:?}");
    }
    let m = r.push(last).unwrap().expect("a complete message");
    assert_eq!(r.pending(), 0);
    m
}

/// The request encodes to exactly `frames` on 0x500+id and decodes back from them.
fn check_request(request: &Request, frames: &[CanFrame]) {
    assert_eq!(request.to_frames(MODULE).unwrap(), frames, "{request:?}");
    let m = reassemble(frames);
    assert_eq!(m.id(), SmpId::new(Channel::Command, MODULE));
    assert_eq!(&m.request().unwrap(), request);
}

/// The reply decodes from exactly `frames` and re-encodes identically (same channel too).
fn check_reply(reply: &Reply, mode: StateMode, frames: &[CanFrame]) {
    let m = reassemble(frames);
    assert_eq!(m.id().module, MODULE);
    assert_eq!(&m.reply(mode).unwrap(), reply, "{frames:?}");
    assert_eq!(reply.to_frames(MODULE).unwrap(), frames, "{reply:?}");
}

/// One single-frame exchange of 1.2.11.
fn exchange(request: Request, req: &[u8], reply: Reply, rep: &[u8]) {
    check_request(&request, &[frame(0x50C, req)]);
    check_reply(&reply, StateMode::ALL, &[frame(0x70C, rep)]);
}

#[test]
fn reference_exchanges_of_1_2_11() {
    let ok = |c| Reply::Ok(c);
    exchange(
        Request::Reference,
        &[0x01, 0x92],
        ok(0x92),
        &[0x03, 0x92, 0x4F, 0x4B],
    );
    exchange(
        Request::Ack,
        &[0x01, 0x8B],
        ok(0x8B),
        &[0x03, 0x8B, 0x4F, 0x4B],
    );
    exchange(
        Request::Stop,
        &[0x01, 0x91],
        ok(0x91),
        &[0x03, 0x91, 0x4F, 0x4B],
    );
    exchange(
        Request::MovePos(MovePos::to(10.0)),
        &[0x05, 0xB0, 0x00, 0x00, 0x20, 0x41],
        Reply::MoveTime {
            command: cmd::MOVE_POS,
            seconds: f32::from_bits(0x4104_CCCD),
        },
        &[0x05, 0xB0, 0xCD, 0xCC, 0x04, 0x41],
    );
    assert!((f32::from_bits(0x4104_CCCD) - 8.3).abs() < 1e-6);
    check_reply(
        &Reply::PositionReached(10.0),
        StateMode::ALL,
        &[frame(0x70C, &[0x05, 0x94, 0x00, 0x00, 0x20, 0x41])],
    );
    exchange(
        Request::MovePosTime(MovePosTime::to(10.0)),
        &[0x05, 0xB1, 0x00, 0x00, 0x20, 0x41],
        Reply::MoveTime {
            command: cmd::MOVE_POS_TIME,
            seconds: 5.0,
        },
        &[0x05, 0xB1, 0x00, 0x00, 0xA0, 0x40],
    );
    exchange(
        Request::SetTargetVel(12.2),
        &[0x05, 0xA0, 0x33, 0x33, 0x43, 0x41],
        ok(0xA0),
        &[0x03, 0xA0, 0x4F, 0x4B],
    );
    exchange(
        Request::SetTargetCur(1.0),
        &[0x05, 0xA3, 0x00, 0x00, 0x80, 0x3F],
        ok(0xA3),
        &[0x03, 0xA3, 0x4F, 0x4B],
    );
    exchange(
        Request::MoveVel {
            velocity: 30.0,
            current: None,
        },
        &[0x05, 0xB5, 0x00, 0x00, 0xF0, 0x41],
        ok(0xB5),
        &[0x03, 0xB5, 0x4F, 0x4B],
    );
    exchange(
        Request::GetConfig(Some(ConfigParam::UnitSystem)),
        &[0x02, 0x80, 0x06],
        Reply::Config(ConfigValue::UnitSystem(UnitSystem::Millimetre)),
        &[0x03, 0x80, 0x06, 0x00],
    );
    exchange(
        Request::SetConfig(ConfigValue::ModuleId(12)),
        &[0x03, 0x81, 0x01, 0x0C],
        Reply::ConfigSet(ConfigParam::ModuleId),
        &[0x04, 0x81, 0x4F, 0x4B, 0x01],
    );
    exchange(
        Request::GetDetailedErrorInfo,
        &[0x01, 0x96],
        Reply::DetailedError(DetailedError {
            severity: Severity::Error,
            code: Code::ERROR_EMERGENCY_STOP,
            data: 0.0,
        }),
        &[0x07, 0x96, 0x88, 0xD9, 0x00, 0x00, 0x00, 0x00],
    );
    exchange(
        Request::ToggleImpulseMessage,
        &[0x01, 0xE7],
        Reply::ImpulseMessages(true),
        &[0x03, 0xE7, 0x4F, 0x4E],
    );
    check_reply(
        &Reply::ImpulseMessages(false),
        StateMode::ALL,
        &[frame(0x70C, &[0x04, 0xE7, 0x4F, 0x46, 0x46])],
    );
}

#[test]
fn the_egl_script_current_with_two_bytes_is_refused() {
    // `03 A3 80 3F` (only the upper float bytes): a wrong parameter count, not a float.
    let m = reassemble(&[frame(0x50C, &[0x03, 0xA3, 0x80, 0x3F])]);
    let e = m.request().unwrap_err();
    assert_eq!(e.command(), Some(cmd::SET_TARGET_CUR));
    assert_eq!(e.code(), Some(Code::INFO_WRONG_PARAMETER));
}

#[test]
fn get_state_all_is_three_fragments_each_way() {
    let request = Request::GetState(Some(StateRequest {
        period: 0.0,
        mode: StateMode::ALL,
    }));
    check_request(
        &request,
        &[frame(0x50C, &[0x06, 0x95, 0x00, 0x00, 0x00, 0x00, 0x07])],
    );
    assert_eq!(request.state_mode(), Some(StateMode::ALL));
    let frames = [
        frame(0x70C, &[0x0F, 0x84, 0x95, 0xD6, 0xA3, 0x70, 0x41, 0x56]),
        frame(0x70C, &[0x09, 0x85, 0xC9, 0x41, 0x40, 0x3C, 0x41, 0xEB]),
        frame(0x70C, &[0x03, 0x86, 0x3E, 0x03, 0x00]),
    ];
    let m = reassemble(&frames);
    let Ok(Reply::State(state)) = m.reply(StateMode::ALL) else {
        panic!("{m:?}")
    };
    assert!((state.position.unwrap() - 15.04).abs() < 1e-5);
    assert!((state.velocity.unwrap() - 3.028).abs() < 1e-3);
    assert!((state.current.unwrap() - 0.459).abs() < 1e-3);
    assert_eq!(state.state, StateByte(0x03));
    assert!(state.state.referenced() && state.state.moving());
    assert_eq!(state.error, Code::NO_ERROR);
    check_reply(&Reply::State(state), StateMode::ALL, &frames);
    // The same reply read with a mode that has fewer floats is a length error.
    assert!(matches!(
        m.reply(StateMode::POSITION),
        Err(DecodeError::StateLength {
            got: 14,
            expected: 6,
            ..
        })
    ));
}

#[test]
fn get_state_after_an_emergency_stop_and_with_position_only() {
    // PY vector get_state2: referenced + brake + move end, error 0xD9, bit 4 not set.
    let mut msg = vec![0x95, 0x53, 0x63, 0xB7, 0x41];
    msg.extend([0; 8]);
    msg.extend([0x61, 0xD9]);
    let frames = encode(MODULE, Channel::Reply, &msg).unwrap();
    assert_eq!(frames.len(), 3);
    let Ok(Reply::State(s)) = reassemble(&frames).reply(StateMode::ALL) else {
        panic!()
    };
    assert!((s.position.unwrap() - 22.9235).abs() < 1e-4);
    assert_eq!((s.velocity, s.current), (Some(0.0), Some(0.0)));
    assert!(s.state.referenced() && s.state.brake() && s.state.move_end() && !s.state.error());
    assert_eq!(s.error, Code::ERROR_EMERGENCY_STOP);

    // Mode 0x01: a single frame `[07 95 pos state err]`.
    let request = Request::GetState(Some(StateRequest {
        period: 0.1,
        mode: StateMode::POSITION,
    }));
    check_request(
        &request,
        &[frame(0x50C, &[0x06, 0x95, 0xCD, 0xCC, 0xCC, 0x3D, 0x01])],
    );
    let reply = Reply::State(State {
        position: Some(10.0),
        state: StateByte(0x81),
        ..State::default()
    });
    check_reply(
        &reply,
        StateMode::POSITION,
        &[frame(
            0x70C,
            &[0x07, 0x95, 0x00, 0x00, 0x20, 0x41, 0x81, 0x00],
        )],
    );
    // Bare GET_STATE.
    check_request(&Request::GetState(None), &[frame(0x50C, &[0x01, 0x95])]);
    assert_eq!(Request::GetState(None).state_mode(), None);
}

#[test]
fn fragmented_requests_of_1_2_3() {
    check_request(
        &Request::MoveVel {
            velocity: 30.0,
            current: Some(1.0),
        },
        &[
            frame(0x50C, &[0x09, 0x84, 0xB5, 0x00, 0x00, 0xF0, 0x41, 0x00]),
            frame(0x50C, &[0x03, 0x86, 0x00, 0x80, 0x3F]),
        ],
    );
    let (p, v, a, c) = (10.0f32, 20.0f32, 30.0f32, 1.5f32);
    let [p0, p1, p2, p3] = p.to_le_bytes();
    let [v0, v1, v2, v3] = v.to_le_bytes();
    let [a0, a1, a2, a3] = a.to_le_bytes();
    let [c0, c1, c2, c3] = c.to_le_bytes();
    check_request(
        &Request::MovePos(MovePos {
            position: p,
            velocity: Some(v),
            acceleration: Some(a),
            current: Some(c),
            jerk: None,
        }),
        &[
            frame(0x50C, &[0x11, 0x84, 0xB0, p0, p1, p2, p3, v0]),
            frame(0x50C, &[0x0B, 0x85, v1, v2, v3, a0, a1, a2]),
            frame(0x50C, &[0x05, 0x86, a3, c0, c1, c2, c3]),
        ],
    );
}

#[test]
fn negative_replies() {
    let refused = |command, code: Code, data: &[u8]| {
        check_reply(
            &Reply::Refused { command, code },
            StateMode::ALL,
            &[frame(0x70C, data)],
        );
    };
    // MOVE_POS beyond the stroke (EGL), not referenced, wrong parameter, message length.
    refused(
        cmd::MOVE_POS,
        Code::INFO_VALUE_LIMIT_MAX,
        &[0x02, 0xB0, 0x1B],
    );
    refused(cmd::MOVE_VEL, Code::NOT_REFERENCED, &[0x02, 0xB5, 0x06]);
    refused(
        cmd::MOVE_POS,
        Code::INFO_WRONG_PARAMETER,
        &[0x02, 0xB0, 0x1E],
    );
    refused(
        cmd::SET_TARGET_CUR,
        Code::INFO_MESSAGE_LENGTH,
        &[0x02, 0xA3, 0x1D],
    );
    // Detailed error info without an error, an unknown command, an error pending.
    refused(
        cmd::GET_DETAILED_ERROR_INFO,
        Code::INFO_FAILED,
        &[0x02, 0x96, 0x05],
    );
    refused(0xB3, Code::INFO_UNKNOWN_COMMAND, &[0x02, 0xB3, 0x04]);
    refused(
        cmd::MOVE_POS,
        Code::ERROR_EMERGENCY_STOP,
        &[0x02, 0xB0, 0xD9],
    );
    // A negative reply on the error channel is accepted as well.
    let m = reassemble(&[frame(0x30C, &[0x02, 0xB0, 0x1B])]);
    assert_eq!(
        m.reply(StateMode::ALL),
        Ok(Reply::Refused {
            command: 0xB0,
            code: Code::INFO_VALUE_LIMIT_MAX
        })
    );
}

#[test]
fn spontaneous_messages_on_both_module_ids() {
    let cases = [
        (Severity::Error, Code::ERROR_EMERGENCY_STOP, 0x88, 0x300),
        (Severity::Error, Code::ERROR_TOW, 0x88, 0x300),
        (Severity::Warning, Code::ERROR_SOFT_LOW, 0x89, 0x300),
        (Severity::Warning, Code::ERROR_SOFT_HIGH, 0x89, 0x300),
        (Severity::Info, Code::INFO_BOOT, 0x8A, 0x700),
    ];
    for (severity, code, command, home) in cases {
        let reply = Reply::Spontaneous { severity, code };
        let data = [0x02, command, code.0];
        // Encoded on its channel: errors/warnings 0x300+id, info 0x700+id.
        assert_eq!(
            reply.to_frames(MODULE).unwrap(),
            [frame(home + u16::from(MODULE), &data)]
        );
        // Accepted on both.
        for base in [0x300u16, 0x700] {
            let m = reassemble(&[frame(base + u16::from(MODULE), &data)]);
            assert_eq!(m.reply(StateMode::ALL), Ok(reply.clone()));
        }
    }
    check_reply(
        &Reply::MoveBlocked(33.5),
        StateMode::ALL,
        &[frame(0x70C, &[0x05, 0x93, 0x00, 0x00, 0x06, 0x42])],
    );
    // A module's message on the command id is not a reply, a request is not on 0x70C.
    let m = reassemble(&[frame(0x50C, &[0x02, 0x88, 0xD9])]);
    assert!(matches!(
        m.reply(StateMode::ALL),
        Err(DecodeError::Channel { .. })
    ));
    let m = reassemble(&[frame(0x70C, &[0x01, 0x92])]);
    assert!(matches!(m.request(), Err(DecodeError::Channel { .. })));
}

#[test]
fn more_exchanges_of_1_2_6() {
    exchange(
        Request::EmergencyStop,
        &[0x01, 0x90],
        Reply::Ok(cmd::CMD_EMERGENCY_STOP),
        &[0x03, 0x90, 0x4F, 0x4B],
    );
    exchange(
        Request::Reboot,
        &[0x01, 0xE0],
        Reply::Ok(0xE0),
        &[0x03, 0xE0, 0x4F, 0x4B],
    );
    exchange(
        Request::ChangeUser { password: vec![] },
        &[0x01, 0xE3],
        Reply::UserChanged(User::User),
        &[0x04, 0xE3, 0x4F, 0x4B, 0x00],
    );
    exchange(
        Request::ChangeUser {
            password: b"Schunk".to_vec(),
        },
        &[0x07, 0xE3, b'S', b'c', b'h', b'u', b'n', b'k'],
        Reply::UserChanged(User::Profi),
        &[0x04, 0xE3, 0x4F, 0x4B, 0x02],
    );
    exchange(
        Request::MovePos(MovePos::to(10.0)),
        &[0x05, 0xB0, 0x00, 0x00, 0x20, 0x41],
        Reply::Ok(cmd::MOVE_POS),
        &[0x03, 0xB0, 0x4F, 0x4B],
    );
    exchange(
        Request::MovePosRel(MovePos::to(-2.5)),
        &[0x05, 0xB8, 0x00, 0x00, 0x20, 0xC0],
        Reply::MoveTime {
            command: cmd::MOVE_POS_REL,
            seconds: 0.5,
        },
        &[0x05, 0xB8, 0x00, 0x00, 0x00, 0x3F],
    );
    exchange(
        Request::MovePosTimeRel(MovePosTime::to(1.0)),
        &[0x05, 0xB9, 0x00, 0x00, 0x80, 0x3F],
        Reply::MoveTime {
            command: cmd::MOVE_POS_TIME_REL,
            seconds: 2.0,
        },
        &[0x05, 0xB9, 0x00, 0x00, 0x00, 0x40],
    );
    for (req, b) in [
        (Request::SetTargetAcc(1.0), 0xA1),
        (Request::SetTargetJerk(1.0), 0xA2),
        (Request::SetTargetTime(1.0), 0xA4),
    ] {
        exchange(
            req,
            &[0x05, b, 0x00, 0x00, 0x80, 0x3F],
            Reply::Ok(b),
            &[0x03, b, 0x4F, 0x4B],
        );
    }

    // The communication test pattern <2f2i2h>, both ways.
    let pattern = [
        0x19, 0x04, 0x9E, 0xBF, 0xA4, 0x70, 0x3C, 0x42, 0x44, 0x33, 0x22, 0x11, 0xCC, 0xDD, 0xEE,
        0xFF, 0x00, 0x02, 0xFE, 0xAF,
    ];
    let mut mc_pc = vec![0xE4];
    mc_pc.extend(pattern);
    check_request(
        &Request::CheckMcPcCommunication,
        &[frame(0x50C, &[0x01, 0xE4])],
    );
    check_reply(
        &Reply::McPcPattern(TestPattern::REFERENCE),
        StateMode::ALL,
        &encode(MODULE, Channel::Reply, &mc_pc).unwrap(),
    );
    let mut pc_mc = vec![0xE5];
    pc_mc.extend(pattern);
    check_request(
        &Request::CheckPcMcCommunication(TestPattern::REFERENCE),
        &encode(MODULE, Channel::Command, &pc_mc).unwrap(),
    );
    check_reply(
        &Reply::PcMcChecked(0),
        StateMode::ALL,
        &[frame(0x70C, &[0x04, 0xE5, 0x4F, 0x4B, 0x00])],
    );

    // Config values of every type.
    check_request(
        &Request::SetConfig(ConfigValue::SoftHigh(69.0)),
        &[frame(0x50C, &[0x06, 0x81, 0x07, 0x00, 0x00, 0x8A, 0x42])],
    );
    check_reply(
        &Reply::Config(ConfigValue::CanBaudrate(500)),
        StateMode::ALL,
        &[frame(0x70C, &[0x04, 0x80, 0x04, 0xF4, 0x01])],
    );
    check_reply(
        &Reply::Config(ConfigValue::SerialNumber(0x0102_0304)),
        StateMode::ALL,
        &[frame(0x70C, &[0x06, 0x80, 0x15, 0x04, 0x03, 0x02, 0x01])],
    );
}

#[test]
fn module_info_is_forty_four_bytes() {
    let mut msg = vec![0x80];
    msg.extend(b"PR-70\0\0\0");
    msg.extend([0x00, 0x00, 0x00, 0x00, 0x79, 0x00, 0x03, 0x00, 0x12, 0x02]);
    msg.extend(b"11:22:27  Jul  3 2008");
    msg.extend([0x00, b'P', b'T', b'A', b' ']);
    assert_eq!(msg.len(), 45);
    check_request(&Request::GetConfig(None), &[frame(0x50C, &[0x01, 0x80])]);
    let frames = encode(MODULE, Channel::Reply, &msg).unwrap();
    assert_eq!(frames.len(), 8);
    assert_eq!(frames[0].data()[..3], [0x2D, 0x84, 0x80]);
    let Ok(Reply::ModuleInfo(info)) = reassemble(&frames).reply(StateMode::ALL) else {
        panic!()
    };
    assert_eq!(info.module_type_str(), "PR-70");
    assert_eq!(
        (
            info.order_number,
            info.firmware_version,
            info.protocol_version,
            info.hardware_version
        ),
        (0, 121, 3, 530)
    );
    assert_eq!(info.firmware_date_str(), "11:22:27  Jul  3 2008");
    check_reply(&Reply::ModuleInfo(info), StateMode::ALL, &frames);
}

#[test]
fn unknown_commands_for_the_emulator() {
    let m = reassemble(&[frame(0x50C, &[0x03, 0xB3, 0x00, 0x00])]);
    let r = m.request().unwrap();
    assert_eq!(
        r,
        Request::Unknown {
            command: 0xB3,
            params: vec![0, 0]
        }
    );
    // The emulator's answer `[02 cmd 04]`.
    let answer = Reply::Refused {
        command: r.command(),
        code: Code::INFO_UNKNOWN_COMMAND,
    };
    assert_eq!(
        answer.to_frames(MODULE).unwrap(),
        [frame(0x70C, &[0x02, 0xB3, 0x04])]
    );
    // A reassembly fault gives what the emulator answers with.
    let e = Reassembler::new()
        .push(&frame(0x50C, &[0x05, 0xB0, 0x00, 0x00]))
        .unwrap_err();
    assert_eq!(
        (e.command(), e.code()),
        (Some(0xB0), Some(Code::INFO_MESSAGE_LENGTH))
    );
}
