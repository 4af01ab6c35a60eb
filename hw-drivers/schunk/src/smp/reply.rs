//! Typed module → master messages: replies on `0x700 + id`, spontaneous errors and
//! warnings on `0x300 + id` (hardware reference 1.2.5–1.2.9).

use super::codes::{Code, cmd};
use super::command::TestPattern;
use super::config::{ConfigParam, ConfigValue, MODULE_INFO_LEN, ModuleInfo};
use super::error::{DecodeError, EncodeError};
use super::fragment::{Message, check_message, encode};
use super::ids::Channel;
use super::state::{State, StateByte, StateMode};
use super::wire::{Reader, Writer};
use crate::frame::CanFrame;

const OK: &[u8] = b"OK";
const ON: &[u8] = b"ON";
const OFF: &[u8] = b"OFF";

/// The kind of a spontaneous message or of detailed error info (1.2.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Severity {
    /// CMD_ERROR 0x88 (sent on `0x300 + id`).
    Error,
    /// CMD_WARNING 0x89 (sent on `0x300 + id`).
    Warning,
    /// CMD_INFO 0x8A (sent on `0x700 + id`).
    Info,
}

impl Severity {
    /// The command code of the message kind.
    pub fn command(self) -> u8 {
        match self {
            Severity::Error => cmd::CMD_ERROR,
            Severity::Warning => cmd::CMD_WARNING,
            Severity::Info => cmd::CMD_INFO,
        }
    }

    /// The kind of a command code, `None` outside 0x88–0x8A.
    pub fn from_command(code: u8) -> Option<Self> {
        match code {
            cmd::CMD_ERROR => Some(Severity::Error),
            cmd::CMD_WARNING => Some(Severity::Warning),
            cmd::CMD_INFO => Some(Severity::Info),
            _ => None,
        }
    }
}

/// The reply to GET_DETAILED_ERROR_INFO: `[type, code, data f32]` (1.2.6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetailedError {
    /// Error, warning or info.
    pub severity: Severity,
    /// The code.
    pub code: Code,
    /// Code-specific data.
    pub data: f32,
}

/// The user level CHANGE_USER reports (1.2.6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum User {
    /// 0: user (default).
    User,
    /// 1: diagnosis.
    Diag,
    /// 2: profi.
    Profi,
    /// 3: advanced.
    Advanced,
    /// A level not in the reference (never 0–3).
    Other(u8),
}

impl User {
    /// The user of a reply byte.
    pub fn from_u8(v: u8) -> Self {
        match v {
            0 => User::User,
            1 => User::Diag,
            2 => User::Profi,
            3 => User::Advanced,
            other => User::Other(other),
        }
    }

    /// The reply byte.
    pub fn to_u8(self) -> u8 {
        match self {
            User::User => 0,
            User::Diag => 1,
            User::Profi => 2,
            User::Advanced => 3,
            User::Other(v) => v,
        }
    }
}

/// A module → master message (1.2.5, 1.2.6).
///
/// Decoding is by command code first. A D-Len 2 message `[02 cmd code]` is a negative
/// reply ([`Reply::Refused`]) for every command except 0x88–0x8A (spontaneous messages).
/// Codes whose reply format the reference does not give decode as [`Reply::Unknown`].
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    /// `"OK"` to CMD_ACK, CMD_EMERGENCY_STOP, CMD_STOP, CMD_REFERENCE, SET_TARGET_*,
    /// MOVE_VEL, CMD_REBOOT, and MOVE_POS* when no time can be estimated. Holds the command.
    Ok(u8),
    /// GET_CONFIG with sub-parameter: `[sub, value]`.
    Config(ConfigValue),
    /// GET_CONFIG without sub-parameter: module info (44 bytes). Told from `[sub, value]`
    /// by its first byte (ASCII module type, not a sub-parameter of 1.2.8) and its length.
    ModuleInfo(ModuleInfo),
    /// SET_CONFIG: `"OK" sub`.
    ConfigSet(ConfigParam),
    /// MOVE_POS / MOVE_POS_REL: estimated duration; MOVE_POS_TIME(_REL): the duration.
    MoveTime {
        /// 0xB0, 0xB1, 0xB8 or 0xB9.
        command: u8,
        /// Seconds.
        seconds: f32,
    },
    /// GET_STATE: the fields of the request's mode (1.2.7).
    State(State),
    /// GET_DETAILED_ERROR_INFO.
    DetailedError(DetailedError),
    /// CHANGE_USER: `"OK" user`.
    UserChanged(User),
    /// CHECK_MC_PC_COMMUNICATION: the test pattern as the module sent it.
    McPcPattern(TestPattern),
    /// CHECK_PC_MC_COMMUNICATION: `"OK"` and a byte (0 in the reference exchange).
    PcMcChecked(u8),
    /// CMD_TOGGLE_IMPULSE_MESSAGE: `"ON"` (true) or `"OFF"` (false).
    ImpulseMessages(bool),
    /// Negative reply `[02 cmd code]` (1.2.5).
    Refused {
        /// The refused command (never 0x88–0x8A).
        command: u8,
        /// Why.
        code: Code,
    },
    /// Spontaneous `[02 88|89|8A code]` (1.2.5).
    Spontaneous {
        /// Error, warning or info.
        severity: Severity,
        /// The code.
        code: Code,
    },
    /// Impulse CMD_POS_REACHED `[05 94 pos]`.
    PositionReached(f32),
    /// Impulse CMD_MOVE_BLOCKED `[05 93 pos]`.
    MoveBlocked(f32),
    /// A command whose reply this codec does not decode, with its parameters.
    Unknown {
        /// The command code (never one decoded above).
        command: u8,
        /// The parameters as received (never exactly one byte: that is a negative reply).
        params: Vec<u8>,
    },
}

fn is_ok_command(c: u8) -> bool {
    use cmd::*;
    matches!(
        c,
        CMD_ACK | CMD_EMERGENCY_STOP | CMD_STOP | CMD_REFERENCE | SET_TARGET_VEL
            ..=SET_TARGET_TIME | MOVE_VEL | CMD_REBOOT
    ) || is_move_pos(c)
}

fn is_move_pos(c: u8) -> bool {
    use cmd::*;
    matches!(
        c,
        MOVE_POS | MOVE_POS_TIME | MOVE_POS_REL | MOVE_POS_TIME_REL
    )
}

fn parameters(command: u8, got: usize, expected: &'static str) -> DecodeError {
    DecodeError::Parameters {
        command,
        got,
        expected,
    }
}

/// `"OK"` followed by one byte.
fn ok_and_byte(command: u8, p: &[u8]) -> Result<u8, DecodeError> {
    match p {
        [b'O', b'K', b] => Ok(*b),
        [_, _, _] => Err(DecodeError::Text {
            command,
            expected: "OK",
            got: p.get(..2).unwrap_or_default().to_vec(),
        }),
        _ => Err(parameters(command, p.len(), "3 (\"OK\", u8)")),
    }
}

fn ok(command: u8, p: &[u8]) -> Result<Reply, DecodeError> {
    match p {
        OK => Ok(Reply::Ok(command)),
        [_, _] => Err(DecodeError::Text {
            command,
            expected: "OK",
            got: p.to_vec(),
        }),
        _ => Err(parameters(command, p.len(), "2 (\"OK\")")),
    }
}

impl Reply {
    /// Whether [`Reply::decode`] gives a typed variant (not `Unknown`) for `command`.
    pub fn is_decoded(command: u8) -> bool {
        use cmd::*;
        is_ok_command(command)
            || matches!(
                command,
                GET_CONFIG
                    | SET_CONFIG
                    | CMD_ERROR
                    | CMD_WARNING
                    | CMD_INFO
                    | CMD_MOVE_BLOCKED
                    | CMD_POS_REACHED
                    | GET_STATE
                    | GET_DETAILED_ERROR_INFO
                    | CHANGE_USER
                    | CHECK_MC_PC_COMMUNICATION
                    | CHECK_PC_MC_COMMUNICATION
                    | CMD_TOGGLE_IMPULSE_MESSAGE
            )
    }

    /// The command code of the message.
    pub fn command(&self) -> u8 {
        use Reply as R;
        match self {
            R::Ok(c) | R::MoveTime { command: c, .. } | R::Refused { command: c, .. } => *c,
            R::Unknown { command, .. } => *command,
            R::Config(_) | R::ModuleInfo(_) => cmd::GET_CONFIG,
            R::ConfigSet(_) => cmd::SET_CONFIG,
            R::State(_) => cmd::GET_STATE,
            R::DetailedError(_) => cmd::GET_DETAILED_ERROR_INFO,
            R::UserChanged(_) => cmd::CHANGE_USER,
            R::McPcPattern(_) => cmd::CHECK_MC_PC_COMMUNICATION,
            R::PcMcChecked(_) => cmd::CHECK_PC_MC_COMMUNICATION,
            R::ImpulseMessages(_) => cmd::CMD_TOGGLE_IMPULSE_MESSAGE,
            R::Spontaneous { severity, .. } => severity.command(),
            R::PositionReached(_) => cmd::CMD_POS_REACHED,
            R::MoveBlocked(_) => cmd::CMD_MOVE_BLOCKED,
        }
    }

    /// The channel a module sends this on: errors and warnings on `0x300 + id`, all else
    /// (including INFO) on `0x700 + id` (1.2.1, 1.2.5; hardware reference section 4.1).
    pub fn channel(&self) -> Channel {
        match self {
            Reply::Spontaneous {
                severity: Severity::Error | Severity::Warning,
                ..
            } => Channel::Error,
            _ => Channel::Reply,
        }
    }

    /// Decodes a module's message (command + parameters). `state_mode` is the mode of the
    /// GET_STATE request being answered (see [`Request::state_mode`](super::Request::state_mode));
    /// it only matters for GET_STATE replies, whose floats cannot be told apart otherwise.
    pub fn decode(message: &[u8], state_mode: StateMode) -> Result<Reply, DecodeError> {
        use Reply as R;
        let Some((&c, p)) = message.split_first() else {
            return Err(DecodeError::Empty);
        };
        if (cmd::FRAG_START..=cmd::FRAG_END).contains(&c) {
            return Err(DecodeError::FragmentMarker(c));
        }
        if let Some(severity) = Severity::from_command(c) {
            return match p {
                [code] => Ok(R::Spontaneous {
                    severity,
                    code: Code(*code),
                }),
                _ => Err(parameters(c, p.len(), "1 (code)")),
            };
        }
        if let [code] = p {
            return Ok(R::Refused {
                command: c,
                code: Code(*code),
            });
        }
        let mut r = Reader::new(p);
        Ok(match c {
            cmd::CMD_POS_REACHED | cmd::CMD_MOVE_BLOCKED => {
                let pos = r
                    .f32()
                    .filter(|_| p.len() == 4)
                    .ok_or_else(|| parameters(c, p.len(), "4 (position f32)"))?;
                if c == cmd::CMD_POS_REACHED {
                    R::PositionReached(pos)
                } else {
                    R::MoveBlocked(pos)
                }
            }
            cmd::GET_CONFIG => match p.first() {
                Some(&sub) if ConfigParam::is_known(sub) => R::Config(ConfigValue::read(p, c)?),
                Some(_) if p.len() == MODULE_INFO_LEN => {
                    R::ModuleInfo(ModuleInfo::read(p).ok_or_else(|| {
                        parameters(c, p.len(), "44 (module info) or sub-parameter and value")
                    })?)
                }
                Some(_) => R::Config(ConfigValue::read(p, c)?),
                None => {
                    return Err(parameters(
                        c,
                        0,
                        "44 (module info) or sub-parameter and value",
                    ));
                }
            },
            cmd::SET_CONFIG => R::ConfigSet(ConfigParam::from_sub(ok_and_byte(c, p)?)),
            c if is_move_pos(c) && p.len() == 4 => R::MoveTime {
                command: c,
                seconds: r.f32().unwrap_or_default(),
            },
            c if is_move_pos(c) && p.len() != 2 => {
                return Err(parameters(c, p.len(), "2 (\"OK\") or 4 (time f32)"));
            }
            cmd::GET_STATE => {
                let expected = state_mode.reply_len();
                if p.len() != expected {
                    return Err(DecodeError::StateLength {
                        mode: state_mode,
                        got: p.len(),
                        expected,
                    });
                }
                let mut float = |on: bool| if on { r.f32() } else { None };
                let position = float(state_mode.position());
                let velocity = float(state_mode.velocity());
                let current = float(state_mode.current());
                R::State(State {
                    position,
                    velocity,
                    current,
                    state: StateByte(r.u8().unwrap_or_default()),
                    error: Code(r.u8().unwrap_or_default()),
                })
            }
            cmd::GET_DETAILED_ERROR_INFO => {
                let (Some(kind), Some(code), Some(data), 0) =
                    (r.u8(), r.u8(), r.f32(), r.remaining())
                else {
                    return Err(parameters(c, p.len(), "6 (type u8, code u8, data f32)"));
                };
                R::DetailedError(DetailedError {
                    severity: Severity::from_command(kind).ok_or(DecodeError::Severity(kind))?,
                    code: Code(code),
                    data,
                })
            }
            cmd::CHANGE_USER => R::UserChanged(User::from_u8(ok_and_byte(c, p)?)),
            cmd::CHECK_MC_PC_COMMUNICATION => R::McPcPattern(
                TestPattern::read(p).ok_or_else(|| parameters(c, p.len(), "20 (test pattern)"))?,
            ),
            cmd::CHECK_PC_MC_COMMUNICATION => R::PcMcChecked(ok_and_byte(c, p)?),
            cmd::CMD_TOGGLE_IMPULSE_MESSAGE => match p {
                ON => R::ImpulseMessages(true),
                OFF => R::ImpulseMessages(false),
                _ => {
                    return Err(DecodeError::Text {
                        command: c,
                        expected: "ON or OFF",
                        got: p.to_vec(),
                    });
                }
            },
            c if is_ok_command(c) => ok(c, p)?,
            _ => R::Unknown {
                command: c,
                params: p.to_vec(),
            },
        })
    }

    /// The message bytes (command + parameters); refuses what would not decode back the
    /// same (e.g. `Ok` for a command without an `"OK"` reply, `Unknown` with a decoded code,
    /// a one-byte positive reply, which reads as a negative one).
    pub fn encode(&self) -> Result<Vec<u8>, EncodeError> {
        use Reply as R;
        let c = self.command();
        let inconsistent = |reason| EncodeError::Inconsistent { command: c, reason };
        let w = Writer::new(c);
        let bytes = match self {
            R::Ok(_) if !is_ok_command(c) => {
                return Err(inconsistent(
                    "this command's positive reply is not \"OK\" (use its variant or Reply::Unknown)",
                ));
            }
            R::Ok(_) => w.bytes(OK).finish(),
            R::Config(v) => {
                let mut b = w.finish();
                v.write(&mut b, c)?;
                if matches!(v, ConfigValue::Other { .. }) && b.len() == 1 + MODULE_INFO_LEN {
                    return Err(inconsistent(
                        "an unknown sub-parameter with 43 value bytes reads as module info",
                    ));
                }
                b
            }
            R::ModuleInfo(info) if ConfigParam::is_known(info.module_type[0]) => {
                return Err(inconsistent(
                    "module info whose type starts with a sub-parameter byte reads as a config value",
                ));
            }
            R::ModuleInfo(info) => {
                let mut b = w.finish();
                info.write(&mut b);
                b
            }
            R::ConfigSet(p) => w.bytes(OK).u8(p.sub()).finish(),
            R::MoveTime { .. } if !is_move_pos(c) => {
                return Err(inconsistent(
                    "only MOVE_POS, MOVE_POS_TIME, MOVE_POS_REL, MOVE_POS_TIME_REL reply a time",
                ));
            }
            R::MoveTime { seconds, .. } => w.f32(*seconds).finish(),
            R::State(s) => {
                let mut w = w;
                for v in [s.position, s.velocity, s.current].into_iter().flatten() {
                    w = w.f32(v);
                }
                w.u8(s.state.0).u8(s.error.0).finish()
            }
            R::DetailedError(d) => w.u8(d.severity.command()).u8(d.code.0).f32(d.data).finish(),
            R::UserChanged(u) => w.bytes(OK).u8(u.to_u8()).finish(),
            R::McPcPattern(t) => t.write(w).finish(),
            R::PcMcChecked(b) => w.bytes(OK).u8(*b).finish(),
            R::ImpulseMessages(on) => w.bytes(if *on { ON } else { OFF }).finish(),
            R::Refused { command, .. } if Severity::from_command(*command).is_some() => {
                return Err(inconsistent(
                    "[02 88|89|8A code] is a spontaneous message, not a refusal",
                ));
            }
            R::Refused { code, .. } | R::Spontaneous { code, .. } => w.u8(code.0).finish(),
            R::PositionReached(pos) | R::MoveBlocked(pos) => w.f32(*pos).finish(),
            R::Unknown { command, .. } if Reply::is_decoded(*command) => {
                return Err(inconsistent(
                    "Reply::Unknown with a command code that has its own variant",
                ));
            }
            R::Unknown { params, .. } => w.bytes(params).finish(),
        };
        if bytes.len() == 2 && !matches!(self, R::Refused { .. } | R::Spontaneous { .. }) {
            return Err(inconsistent(
                "a reply with one parameter byte reads as a negative reply [02 cmd code]",
            ));
        }
        check_message(&bytes)?;
        Ok(bytes)
    }

    /// The frames on [`channel`](Reply::channel)` + module_id` (fragmented if D-Len > 7).
    pub fn to_frames(&self, module_id: u8) -> Result<Vec<CanFrame>, EncodeError> {
        encode(module_id, self.channel(), &self.encode()?)
    }
}

impl Message {
    /// The message as a module's message; it must be on `0x700 + id` or `0x300 + id` (both
    /// accept every kind, 1.2.5). `state_mode` as for [`Reply::decode`].
    pub fn reply(&self, state_mode: StateMode) -> Result<Reply, DecodeError> {
        match self.id().channel {
            Channel::Reply | Channel::Error => Reply::decode(self.bytes(), state_mode),
            got => Err(DecodeError::Channel {
                got,
                expected: "reply (module → master)",
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_and_spontaneous() {
        let m = StateMode::ALL;
        assert_eq!(
            Reply::decode(&[0xB0, 0x1B], m),
            Ok(Reply::Refused {
                command: 0xB0,
                code: Code::INFO_VALUE_LIMIT_MAX
            })
        );
        assert_eq!(
            Reply::decode(&[0x88, 0xD9], m),
            Ok(Reply::Spontaneous {
                severity: Severity::Error,
                code: Code::ERROR_EMERGENCY_STOP
            })
        );
        assert_eq!(
            Reply::decode(&[0x88, 0xD9, 0], m),
            Err(parameters(0x88, 2, "1 (code)"))
        );
        let refusal = Reply::Refused {
            command: 0x89,
            code: Code(1),
        };
        assert!(refusal.encode().is_err());
        assert_eq!(
            Reply::Spontaneous {
                severity: Severity::Info,
                code: Code::INFO_BOOT
            }
            .channel(),
            Channel::Reply
        );
    }

    #[test]
    fn text_faults_are_reported() {
        let m = StateMode::ALL;
        assert_eq!(
            Reply::decode(&[0x91, b'N', b'O'], m)
                .unwrap_err()
                .to_string(),
            "0x91 CMD_STOP: expected the text \"OK\", got [4E, 4F]"
        );
        assert!(matches!(
            Reply::decode(&[0xE7, b'O', b'N', b'N'], m),
            Err(DecodeError::Text { .. })
        ));
        assert!(matches!(
            Reply::decode(&[0x81, b'O', b'K'], m),
            Err(DecodeError::Parameters { command: 0x81, .. })
        ));
        assert!(matches!(
            Reply::decode(&[0x96, 0x77, 0xD9, 0, 0, 0, 0], m),
            Err(DecodeError::Severity(0x77))
        ));
        assert!(Reply::Ok(0x95).encode().is_err());
        // Found by the fuzz tests: a fragment marker as command, module info that would read
        // as a config value.
        assert_eq!(
            Reply::decode(&[0x84], m),
            Err(DecodeError::FragmentMarker(0x84))
        );
        assert_eq!(
            super::super::Request::decode(&[0x86, 1]),
            Err(DecodeError::FragmentMarker(0x86))
        );
        let info = ModuleInfo {
            module_type: [1, 0, 0, 0, 0, 0, 0, 0],
            order_number: 0,
            firmware_version: 0,
            protocol_version: 0,
            hardware_version: 0,
            firmware_date: [0; 21],
            reserved: [0; 5],
        };
        assert!(matches!(
            Reply::ModuleInfo(info).encode(),
            Err(EncodeError::Inconsistent { command: 0x80, .. })
        ));
        assert!(Reply::Config(ConfigValue::Eeprom(vec![])).encode().is_err());
        assert!(
            Reply::Unknown {
                command: 0xB3,
                params: vec![1]
            }
            .encode()
            .is_err()
        );
    }
}
