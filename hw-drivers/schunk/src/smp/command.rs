//! Typed requests, master → module on `0x500 + id` (hardware reference 1.2.6–1.2.8).

use super::codes::cmd;
use super::config::{ConfigParam, ConfigValue};
use super::error::{DecodeError, EncodeError};
use super::fragment::{Message, check_message, encode};
use super::ids::Channel;
use super::state::StateMode;
use super::wire::{Reader, Writer};
use crate::frame::CanFrame;

/// GET_STATE parameters (1.2.7): `period` 0 asks for one reply, `period > 0` for a reply
/// every `period` seconds (until a GET_STATE with period 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateRequest {
    /// Seconds between replies, 0 for one reply.
    pub period: f32,
    /// Which floats the replies carry.
    pub mode: StateMode,
}

/// MOVE_POS / MOVE_POS_REL parameters (1.2.6): target and optional velocity,
/// acceleration, current and jerk. Optional parameters may only be left out from the end:
/// a `Some` after a `None` cannot be encoded.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MovePos {
    /// Target position (MOVE_POS) or distance (MOVE_POS_REL).
    pub position: f32,
    /// Velocity for this and later motions.
    pub velocity: Option<f32>,
    /// Acceleration.
    pub acceleration: Option<f32>,
    /// Current (limit), A.
    pub current: Option<f32>,
    /// Jerk.
    pub jerk: Option<f32>,
}

/// MOVE_POS_TIME / MOVE_POS_TIME_REL parameters (1.2.6): like [`MovePos`] with the motion's
/// duration last instead of the jerk. Optional parameters may only be left out from the end.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MovePosTime {
    /// Target position (MOVE_POS_TIME) or distance (MOVE_POS_TIME_REL).
    pub position: f32,
    /// Velocity.
    pub velocity: Option<f32>,
    /// Acceleration.
    pub acceleration: Option<f32>,
    /// Current (limit), A.
    pub current: Option<f32>,
    /// Duration of the motion, s.
    pub time: Option<f32>,
}

impl MovePos {
    /// A motion to `position` with the stored targets.
    pub fn to(position: f32) -> Self {
        Self {
            position,
            ..Self::default()
        }
    }

    fn tail(&self) -> [Option<f32>; 4] {
        [self.velocity, self.acceleration, self.current, self.jerk]
    }

    fn from_floats(f: &[f32]) -> Self {
        Self {
            position: f.first().copied().unwrap_or_default(),
            velocity: f.get(1).copied(),
            acceleration: f.get(2).copied(),
            current: f.get(3).copied(),
            jerk: f.get(4).copied(),
        }
    }
}

impl MovePosTime {
    /// A motion to `position` with the stored targets.
    pub fn to(position: f32) -> Self {
        Self {
            position,
            ..Self::default()
        }
    }

    fn tail(&self) -> [Option<f32>; 4] {
        [self.velocity, self.acceleration, self.current, self.time]
    }

    fn from_floats(f: &[f32]) -> Self {
        Self {
            position: f.first().copied().unwrap_or_default(),
            velocity: f.get(1).copied(),
            acceleration: f.get(2).copied(),
            current: f.get(3).copied(),
            time: f.get(4).copied(),
        }
    }
}

/// The communication test pattern `<2f2i2h>` of CHECK_MC_PC / CHECK_PC_MC (1.2.6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TestPattern {
    /// Two f32.
    pub floats: [f32; 2],
    /// Two i32.
    pub ints: [i32; 2],
    /// Two i16.
    pub shorts: [i16; 2],
}

impl TestPattern {
    /// The pattern a correct link carries: −1.2345, 47.11, 287454020, −1122868, 512, −20482.
    pub const REFERENCE: TestPattern = TestPattern {
        floats: [-1.2345, 47.11],
        ints: [287_454_020, -1_122_868],
        shorts: [512, -20_482],
    };

    /// Encoded size.
    pub const LEN: usize = 20;

    pub(crate) fn write(&self, w: Writer) -> Writer {
        w.f32(self.floats[0])
            .f32(self.floats[1])
            .i32(self.ints[0])
            .i32(self.ints[1])
            .i16(self.shorts[0])
            .i16(self.shorts[1])
    }

    pub(crate) fn read(params: &[u8]) -> Option<Self> {
        if params.len() != Self::LEN {
            return None;
        }
        let mut r = Reader::new(params);
        Some(Self {
            floats: [r.f32()?, r.f32()?],
            ints: [r.i32()?, r.i32()?],
            shorts: [r.i16()?, r.i16()?],
        })
    }
}

/// A master → module message (1.2.6). Commands the reference lists without a verified
/// format (0x82, 0x83, 0x97, 0xA6, 0xA7, 0xB3, 0xB7, 0xE6) and any other code decode as
/// [`Request::Unknown`].
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// 0x80: module info (`None`) or one sub-parameter.
    GetConfig(Option<ConfigParam>),
    /// 0x81: writes a sub-parameter.
    SetConfig(ConfigValue),
    /// 0x8B: acknowledges (clears) a pending error.
    Ack,
    /// 0x90: immediate stop.
    EmergencyStop,
    /// 0x91: controlled stop.
    Stop,
    /// 0x92: homing.
    Reference,
    /// 0x95: with period and mode, or bare `[01 95]` (`None`).
    GetState(Option<StateRequest>),
    /// 0x96.
    GetDetailedErrorInfo,
    /// 0xA0.
    SetTargetVel(f32),
    /// 0xA1.
    SetTargetAcc(f32),
    /// 0xA2.
    SetTargetJerk(f32),
    /// 0xA3.
    SetTargetCur(f32),
    /// 0xA4.
    SetTargetTime(f32),
    /// 0xB0: absolute motion.
    MovePos(MovePos),
    /// 0xB1: absolute motion in a given time.
    MovePosTime(MovePosTime),
    /// 0xB8: relative motion.
    MovePosRel(MovePos),
    /// 0xB9: relative motion in a given time.
    MovePosTimeRel(MovePosTime),
    /// 0xB5: velocity motion, optionally with a current limit.
    MoveVel {
        /// Velocity.
        velocity: f32,
        /// Current limit, A.
        current: Option<f32>,
    },
    /// 0xE0.
    Reboot,
    /// 0xE3: user level change; an empty password returns to the default user.
    ChangeUser {
        /// ASCII password, as sent.
        password: Vec<u8>,
    },
    /// 0xE4: asks the module for the test pattern.
    CheckMcPcCommunication,
    /// 0xE5: sends the test pattern to the module.
    CheckPcMcCommunication(TestPattern),
    /// 0xE7: switches impulse messages on/off.
    ToggleImpulseMessage,
    /// A command this codec does not decode (a module answers `[02 cmd 04]`).
    Unknown {
        /// The command code (never one decoded above).
        command: u8,
        /// The parameters as received.
        params: Vec<u8>,
    },
}

fn parameters(command: u8, got: usize, expected: &'static str) -> DecodeError {
    DecodeError::Parameters {
        command,
        got,
        expected,
    }
}

/// Reads `params` as f32 whose count is in `counts`.
fn floats(
    command: u8,
    params: &[u8],
    counts: std::ops::RangeInclusive<usize>,
    expected: &'static str,
) -> Result<Vec<f32>, DecodeError> {
    let n = params.len() / 4;
    if !params.len().is_multiple_of(4) || !counts.contains(&n) {
        return Err(parameters(command, params.len(), expected));
    }
    Ok(params
        .chunks_exact(4)
        .filter_map(|c| c.try_into().ok().map(f32::from_le_bytes))
        .collect())
}

fn one_float(command: u8, params: &[u8]) -> Result<f32, DecodeError> {
    Reader::new(params)
        .f32()
        .filter(|_| params.len() == 4)
        .ok_or_else(|| parameters(command, params.len(), "4 (one f32)"))
}

fn none(command: u8, params: &[u8], r: Request) -> Result<Request, DecodeError> {
    if params.is_empty() {
        Ok(r)
    } else {
        Err(parameters(command, params.len(), "0"))
    }
}

const MOVE_POS_LENS: &str = "4, 8, 12, 16 or 20 (position [, vel, acc, cur, jerk/time])";

impl Request {
    /// Whether [`Request::decode`] gives a typed variant (not `Unknown`) for `command`.
    pub fn is_decoded(command: u8) -> bool {
        use cmd::*;
        matches!(
            command,
            GET_CONFIG
                | SET_CONFIG
                | CMD_ACK
                | CMD_EMERGENCY_STOP
                | CMD_STOP
                | CMD_REFERENCE
                | GET_STATE
                | GET_DETAILED_ERROR_INFO
                | SET_TARGET_VEL
                ..=SET_TARGET_TIME
                    | MOVE_POS
                    | MOVE_POS_TIME
                    | MOVE_VEL
                    | MOVE_POS_REL
                    | MOVE_POS_TIME_REL
                    | CMD_REBOOT
                    | CHANGE_USER
                    | CHECK_MC_PC_COMMUNICATION
                    | CHECK_PC_MC_COMMUNICATION
                    | CMD_TOGGLE_IMPULSE_MESSAGE
        )
    }

    /// The command code.
    pub fn command(&self) -> u8 {
        use Request as R;
        match self {
            R::GetConfig(_) => cmd::GET_CONFIG,
            R::SetConfig(_) => cmd::SET_CONFIG,
            R::Ack => cmd::CMD_ACK,
            R::EmergencyStop => cmd::CMD_EMERGENCY_STOP,
            R::Stop => cmd::CMD_STOP,
            R::Reference => cmd::CMD_REFERENCE,
            R::GetState(_) => cmd::GET_STATE,
            R::GetDetailedErrorInfo => cmd::GET_DETAILED_ERROR_INFO,
            R::SetTargetVel(_) => cmd::SET_TARGET_VEL,
            R::SetTargetAcc(_) => cmd::SET_TARGET_ACC,
            R::SetTargetJerk(_) => cmd::SET_TARGET_JERK,
            R::SetTargetCur(_) => cmd::SET_TARGET_CUR,
            R::SetTargetTime(_) => cmd::SET_TARGET_TIME,
            R::MovePos(_) => cmd::MOVE_POS,
            R::MovePosTime(_) => cmd::MOVE_POS_TIME,
            R::MovePosRel(_) => cmd::MOVE_POS_REL,
            R::MovePosTimeRel(_) => cmd::MOVE_POS_TIME_REL,
            R::MoveVel { .. } => cmd::MOVE_VEL,
            R::Reboot => cmd::CMD_REBOOT,
            R::ChangeUser { .. } => cmd::CHANGE_USER,
            R::CheckMcPcCommunication => cmd::CHECK_MC_PC_COMMUNICATION,
            R::CheckPcMcCommunication(_) => cmd::CHECK_PC_MC_COMMUNICATION,
            R::ToggleImpulseMessage => cmd::CMD_TOGGLE_IMPULSE_MESSAGE,
            R::Unknown { command, .. } => *command,
        }
    }

    /// The mode the replies to this request are decoded with: the mode of a GET_STATE
    /// with parameters, `None` otherwise (the reference does not say which fields a bare
    /// `[01 95]` is answered with).
    pub fn state_mode(&self) -> Option<StateMode> {
        match self {
            Request::GetState(Some(s)) => Some(s.mode),
            _ => None,
        }
    }

    /// Decodes a message (command + parameters), checking the parameter count against
    /// 1.2.6 (only the allowed optional-tail lengths).
    pub fn decode(message: &[u8]) -> Result<Request, DecodeError> {
        use Request as R;
        let Some((&c, p)) = message.split_first() else {
            return Err(DecodeError::Empty);
        };
        if (cmd::FRAG_START..=cmd::FRAG_END).contains(&c) {
            return Err(DecodeError::FragmentMarker(c));
        }
        Ok(match c {
            cmd::GET_CONFIG => match p {
                [] => R::GetConfig(None),
                [sub] => R::GetConfig(Some(ConfigParam::from_sub(*sub))),
                _ => return Err(parameters(c, p.len(), "0 or 1 (sub-parameter)")),
            },
            cmd::SET_CONFIG => R::SetConfig(ConfigValue::read(p, c)?),
            cmd::CMD_ACK => none(c, p, R::Ack)?,
            cmd::CMD_EMERGENCY_STOP => none(c, p, R::EmergencyStop)?,
            cmd::CMD_STOP => none(c, p, R::Stop)?,
            cmd::CMD_REFERENCE => none(c, p, R::Reference)?,
            cmd::GET_STATE => {
                if p.is_empty() {
                    R::GetState(None)
                } else {
                    let mut r = Reader::new(p);
                    match (r.f32(), r.u8(), r.remaining()) {
                        (Some(period), Some(mode), 0) => R::GetState(Some(StateRequest {
                            period,
                            mode: StateMode(mode),
                        })),
                        _ => return Err(parameters(c, p.len(), "0 or 5 (period f32, mode u8)")),
                    }
                }
            }
            cmd::GET_DETAILED_ERROR_INFO => none(c, p, R::GetDetailedErrorInfo)?,
            cmd::SET_TARGET_VEL => R::SetTargetVel(one_float(c, p)?),
            cmd::SET_TARGET_ACC => R::SetTargetAcc(one_float(c, p)?),
            cmd::SET_TARGET_JERK => R::SetTargetJerk(one_float(c, p)?),
            cmd::SET_TARGET_CUR => R::SetTargetCur(one_float(c, p)?),
            cmd::SET_TARGET_TIME => R::SetTargetTime(one_float(c, p)?),
            cmd::MOVE_POS => R::MovePos(MovePos::from_floats(&floats(c, p, 1..=5, MOVE_POS_LENS)?)),
            cmd::MOVE_POS_REL => {
                R::MovePosRel(MovePos::from_floats(&floats(c, p, 1..=5, MOVE_POS_LENS)?))
            }
            cmd::MOVE_POS_TIME => R::MovePosTime(MovePosTime::from_floats(&floats(
                c,
                p,
                1..=5,
                MOVE_POS_LENS,
            )?)),
            cmd::MOVE_POS_TIME_REL => R::MovePosTimeRel(MovePosTime::from_floats(&floats(
                c,
                p,
                1..=5,
                MOVE_POS_LENS,
            )?)),
            cmd::MOVE_VEL => {
                let f = floats(c, p, 1..=2, "4 or 8 (velocity [, current])")?;
                R::MoveVel {
                    velocity: f.first().copied().unwrap_or_default(),
                    current: f.get(1).copied(),
                }
            }
            cmd::CMD_REBOOT => none(c, p, R::Reboot)?,
            cmd::CHANGE_USER => R::ChangeUser {
                password: p.to_vec(),
            },
            cmd::CHECK_MC_PC_COMMUNICATION => none(c, p, R::CheckMcPcCommunication)?,
            cmd::CHECK_PC_MC_COMMUNICATION => R::CheckPcMcCommunication(
                TestPattern::read(p).ok_or_else(|| parameters(c, p.len(), "20 (test pattern)"))?,
            ),
            cmd::CMD_TOGGLE_IMPULSE_MESSAGE => none(c, p, R::ToggleImpulseMessage)?,
            _ => R::Unknown {
                command: c,
                params: p.to_vec(),
            },
        })
    }

    /// The message bytes (command + parameters); refuses what would not decode back the
    /// same (gaps in optional parameters, `Unknown` with a decoded code, over-long data).
    pub fn encode(&self) -> Result<Vec<u8>, EncodeError> {
        use Request as R;
        let c = self.command();
        let w = Writer::new(c);
        let bytes = match self {
            R::GetConfig(None) => w.finish(),
            R::GetConfig(Some(p)) => w.u8(p.sub()).finish(),
            R::SetConfig(v) => {
                let mut b = w.finish();
                v.write(&mut b, c)?;
                b
            }
            R::Ack
            | R::EmergencyStop
            | R::Stop
            | R::Reference
            | R::GetDetailedErrorInfo
            | R::Reboot
            | R::CheckMcPcCommunication
            | R::ToggleImpulseMessage
            | R::GetState(None) => w.finish(),
            R::GetState(Some(s)) => w.f32(s.period).u8(s.mode.0).finish(),
            R::SetTargetVel(v)
            | R::SetTargetAcc(v)
            | R::SetTargetJerk(v)
            | R::SetTargetCur(v)
            | R::SetTargetTime(v) => w.f32(*v).finish(),
            R::MovePos(m) | R::MovePosRel(m) => move_params(w, c, m.position, m.tail())?,
            R::MovePosTime(m) | R::MovePosTimeRel(m) => move_params(w, c, m.position, m.tail())?,
            R::MoveVel { velocity, current } => {
                let w = w.f32(*velocity);
                match current {
                    Some(i) => w.f32(*i).finish(),
                    None => w.finish(),
                }
            }
            R::ChangeUser { password } => w.bytes(password).finish(),
            R::CheckPcMcCommunication(t) => t.write(w).finish(),
            R::Unknown { command, params } => {
                if Request::is_decoded(*command) {
                    return Err(EncodeError::Inconsistent {
                        command: *command,
                        reason: "Request::Unknown with a command code that has its own variant",
                    });
                }
                w.bytes(params).finish()
            }
        };
        check_message(&bytes)?;
        Ok(bytes)
    }

    /// The frames on `0x500 + module_id` (fragmented if D-Len > 7).
    pub fn to_frames(&self, module_id: u8) -> Result<Vec<CanFrame>, EncodeError> {
        encode(module_id, Channel::Command, &self.encode()?)
    }
}

fn move_params(
    w: Writer,
    command: u8,
    position: f32,
    tail: [Option<f32>; 4],
) -> Result<Vec<u8>, EncodeError> {
    let mut w = w.f32(position);
    let mut ended = false;
    for v in tail {
        match (v, ended) {
            (Some(v), false) => w = w.f32(v),
            (Some(_), true) => {
                return Err(EncodeError::Inconsistent {
                    command,
                    reason: "an optional parameter follows one left out (only trailing ones may be omitted)",
                });
            }
            (None, _) => ended = true,
        }
    }
    Ok(w.finish())
}

impl Message {
    /// The message as a request; it must be on the command channel (`0x500 + id`).
    pub fn request(&self) -> Result<Request, DecodeError> {
        match self.id().channel {
            Channel::Command => Request::decode(self.bytes()),
            got => Err(DecodeError::Channel {
                got,
                expected: "request (master → module)",
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn optional_tails_only_in_allowed_lengths() {
        for n in 0..=24 {
            let mut msg = vec![cmd::MOVE_POS];
            msg.extend(std::iter::repeat_n(0u8, n));
            let r = Request::decode(&msg);
            if matches!(n, 4 | 8 | 12 | 16 | 20) {
                assert!(r.is_ok(), "{n}");
            } else {
                let e = r.unwrap_err();
                assert_eq!(e.command(), Some(cmd::MOVE_POS));
                assert_eq!(e.code(), Some(super::super::Code::INFO_WRONG_PARAMETER));
            }
        }
        let gap = Request::MovePos(MovePos {
            acceleration: Some(1.0),
            ..MovePos::to(1.0)
        });
        assert!(matches!(
            gap.encode(),
            Err(EncodeError::Inconsistent { command: 0xB0, .. })
        ));
        assert_eq!(
            Request::decode(&[0xB5, 0, 0, 0xF0, 0x41, 0])
                .unwrap_err()
                .to_string(),
            "0xB5 MOVE_VEL: 5 parameter bytes, expected 4 or 8 (velocity [, current])"
        );
    }

    #[test]
    fn move_pos_with_all_parameters_is_d_len_21() {
        let r = Request::MovePosTime(MovePosTime {
            position: 1.0,
            velocity: Some(2.0),
            acceleration: Some(3.0),
            current: Some(4.0),
            time: Some(5.0),
        });
        let b = r.encode().unwrap();
        assert_eq!(b.len(), 21);
        assert_eq!(Request::decode(&b), Ok(r));
        let four = Request::MovePos(MovePos {
            position: 1.0,
            velocity: Some(2.0),
            acceleration: Some(3.0),
            current: Some(4.0),
            jerk: None,
        });
        let frames = four.to_frames(12).unwrap();
        assert_eq!(frames.len(), 3);
        assert_eq!(frames[0].data()[..3], [0x11, 0x84, 0xB0]);
        assert_eq!(frames[1].data()[..2], [0x0B, 0x85]);
        assert_eq!(frames[2].data()[..2], [0x05, 0x86]);
    }

    #[test]
    fn unknown_commands_keep_their_bytes() {
        assert_eq!(
            Request::decode(&[0xB3, 1, 2, 3, 4]),
            Ok(Request::Unknown {
                command: 0xB3,
                params: vec![1, 2, 3, 4]
            })
        );
        assert!(
            Request::Unknown {
                command: 0x91,
                params: vec![]
            }
            .encode()
            .is_err()
        );
        assert_eq!(Request::decode(&[]), Err(DecodeError::Empty));
    }

    #[test]
    fn test_pattern_bytes() {
        let r = Request::CheckPcMcCommunication(TestPattern::REFERENCE);
        let b = r.encode().unwrap();
        assert_eq!(
            b,
            [
                0xE5, 0x19, 0x04, 0x9E, 0xBF, 0xA4, 0x70, 0x3C, 0x42, 0x44, 0x33, 0x22, 0x11, 0xCC,
                0xDD, 0xEE, 0xFF, 0x00, 0x02, 0xFE, 0xAF
            ]
        );
        assert_eq!(Request::decode(&b), Ok(r));
    }
}
