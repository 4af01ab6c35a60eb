//! `autodidact bench ipc`: zero-copy shared memory against a Unix domain socket, two real
//! processes, the same bytes, measured side by side in one run.
//!
//! Each message is a cloud of `points` points (16 B each). The sender fills it (in shared
//! memory for iceoryx2, in a buffer for the socket), stamps `CLOCK_MONOTONIC` and sends. The
//! receiver records
//! * **recv**: when the data is available to it (iceoryx2: the sample is taken off the queue
//!   after the WaitSet woke; socket: the last byte is read), and
//! * **done**: when it has read every point (Σz, so nothing is optimised away).
//!
//! Both paths are lossless (iceoryx2 with back-pressure after the subscriber connected, the
//! socket by construction), so both receivers see every message. The first `WARMUP`
//! messages of each path are not counted.

use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use shared_types::clock::monotonic_ns;
use shared_types::config::TransportConfig;
use shared_types::{CloudHeader, PointXYZRGB, StageId};
use transport::{
    CloudPublisher, CloudPublisherOptions, CloudSubscriber, Delivery, Recv, Transport,
};

use crate::latency_stats::percentiles;
use process_guard::ChildGuard;

/// Messages sent before measuring, per path.
pub const WARMUP: usize = 20;
const SERVICE: &str = "bench/cloud";

/// What to send.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchParams {
    pub points: usize,
    pub messages: usize,
    /// Messages per second; 0 = as fast as possible.
    pub rate_hz: f64,
}

/// Figures of one path, as in the `--json` output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PathFigures {
    pub recv_p50_us: f64,
    pub recv_p99_us: f64,
    pub recv_max_us: f64,
    pub done_p50_us: f64,
    pub done_p99_us: f64,
    pub done_max_us: f64,
    pub msgs_per_s: f64,
    /// Measured messages the receiver got (should equal `messages`).
    pub received: usize,
}

/// The `--json` object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BenchReport {
    pub points: usize,
    pub messages: usize,
    pub rate_hz: f64,
    pub zero_copy: PathFigures,
    pub uds: PathFigures,
    /// uds recv p50 / zero-copy recv p50.
    pub recv_p50_ratio: f64,
    pub done_p50_ratio: f64,
}

/// What the receiving process reports back on stdout.
#[derive(Debug, Serialize, Deserialize)]
pub struct PeerResult {
    pub recv_ns: Vec<u64>,
    pub done_ns: Vec<u64>,
    /// Monotonic time of the first measured receive and of the last done.
    pub first_recv_ns: u64,
    pub last_done_ns: u64,
    pub checksum: f64,
}

fn figures(r: &PeerResult) -> Result<PathFigures, String> {
    let recv = percentiles(&r.recv_ns).ok_or("receiver measured no message")?;
    let done = percentiles(&r.done_ns).ok_or("receiver measured no message")?;
    let span_s = (r.last_done_ns.saturating_sub(r.first_recv_ns)) as f64 / 1e9;
    Ok(PathFigures {
        recv_p50_us: recv.p50_us,
        recv_p99_us: recv.p99_us,
        recv_max_us: recv.max_us,
        done_p50_us: done.p50_us,
        done_p99_us: done.p99_us,
        done_max_us: done.max_us,
        msgs_per_s: if span_s > 0.0 && r.recv_ns.len() > 1 {
            (r.recv_ns.len() - 1) as f64 / span_s
        } else {
            0.0
        },
        received: r.recv_ns.len(),
    })
}

/// The point `i` of message `k`: cheap, but different per message so no cache holds it.
fn bench_point(i: usize, k: usize) -> PointXYZRGB {
    PointXYZRGB::new(
        i as f32 * 1e-4,
        k as f32,
        1.0 + (i & 0xff) as f32 * 1e-3,
        i as u32,
    )
}

/// Paces sends on an absolute schedule.
struct Pacer {
    period: Option<Duration>,
    next: Instant,
}

impl Pacer {
    fn new(rate_hz: f64) -> Self {
        Self {
            period: (rate_hz > 0.0).then(|| Duration::from_secs_f64(1.0 / rate_hz)),
            next: Instant::now(),
        }
    }

    fn wait(&mut self) {
        if let Some(p) = self.period {
            let now = Instant::now();
            if self.next > now {
                std::thread::sleep(self.next - now);
            }
            self.next = self.next.max(now) + p;
        }
    }
}

fn bench_transport(prefix: &str, points: usize) -> TransportConfig {
    let mut cfg = TransportConfig {
        prefix: prefix.into(),
        // The shipped iceoryx2 config when run from the repository, else iceoryx2's defaults.
        iceoryx2_config: Some(transport::default_config_dir().join("iceoryx2.toml"))
            .filter(|p| p.is_file()),
        ..Default::default()
    };
    cfg.clouds.max_points = points as u32;
    cfg.clouds.max_subscribers = 1;
    cfg.clouds.subscriber_buffer = 2;
    cfg.clouds.subscriber_max_borrowed = 1;
    cfg
}

fn peer_command(exe: &Path, mode: &str, endpoint: &str, p: &BenchParams) -> Command {
    let mut c = Command::new(exe);
    c.args(["bench", "ipc-peer", "--mode", mode, "--endpoint", endpoint])
        .args(["--points", &p.points.to_string()])
        .args(["--messages", &(p.messages + WARMUP).to_string()])
        .stdout(Stdio::piped());
    c
}

fn collect_peer(child: ChildGuard, what: &str) -> Result<PeerResult, String> {
    let out = child
        .into_inner()
        .wait_with_output()
        .map_err(|e| format!("{what} receiver: {e}"))?;
    if !out.status.success() {
        return Err(format!("{what} receiver failed ({})", out.status));
    }
    serde_json::from_slice(&out.stdout).map_err(|e| format!("{what} receiver output: {e}"))
}

/// Runs both paths with the same parameters, zero-copy first.
pub fn run(params: &BenchParams) -> Result<BenchReport, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let zero_copy = figures(&run_zero_copy(&exe, params)?)?;
    let uds = figures(&run_uds(&exe, params)?)?;
    Ok(BenchReport {
        points: params.points,
        messages: params.messages,
        rate_hz: params.rate_hz,
        recv_p50_ratio: uds.recv_p50_us / zero_copy.recv_p50_us,
        done_p50_ratio: uds.done_p50_us / zero_copy.done_p50_us,
        zero_copy,
        uds,
    })
}

fn run_zero_copy(exe: &Path, p: &BenchParams) -> Result<PeerResult, String> {
    let prefix = format!("adt_bench_{}_", std::process::id());
    let cfg = bench_transport(&prefix, p.points);
    let t = Transport::open("bench_pub", &cfg).map_err(|e| e.to_string())?;
    let mut publisher = CloudPublisher::<CloudHeader>::new(
        &t,
        SERVICE,
        CloudPublisherOptions {
            delivery: Delivery::Lossless,
            stage: StageId::Tool,
            max_points: Some(p.points),
        },
    )
    .map_err(|e| e.to_string())?;
    let child = ChildGuard::spawn(
        "zero-copy receiver",
        &mut peer_command(exe, "zero-copy", &prefix, p),
    )
    .map_err(|e| e.to_string())?;
    publisher
        .wait_for_subscribers(1, Duration::from_secs(30))
        .map_err(|e| e.to_string())?;
    let mut pacer = Pacer::new(p.rate_hz);
    for k in 0..p.messages + WARMUP {
        pacer.wait();
        let mut loan = publisher.loan(p.points).map_err(|e| e.to_string())?;
        *loan.header_mut() = CloudHeader {
            width: p.points as u32,
            height: 1,
            ..Default::default()
        };
        let ready = loan.write_from_fn(|i| bench_point(i, k));
        // `send` stamps the stage's out time immediately before handing the sample over.
        publisher.send(ready).map_err(|e| e.to_string())?;
    }
    let result = collect_peer(child, "zero-copy");
    drop(publisher);
    drop(t);
    transport::remove_prefix_leftovers(&prefix);
    result
}

fn as_bytes_mut(points: &mut [PointXYZRGB]) -> &mut [u8] {
    // SAFETY: PointXYZRGB is #[repr(C)], 16 bytes of f32/u32 without padding; every byte
    // pattern is a valid value.
    unsafe {
        std::slice::from_raw_parts_mut(points.as_mut_ptr().cast(), std::mem::size_of_val(points))
    }
}

fn run_uds(exe: &Path, p: &BenchParams) -> Result<PeerResult, String> {
    let path: PathBuf = std::env::temp_dir().join(format!("adt_bench_{}.sock", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let listener = UnixListener::bind(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    listener.set_nonblocking(true).map_err(|e| e.to_string())?;
    let mut child = ChildGuard::spawn(
        "socket receiver",
        &mut peer_command(exe, "uds", &path.to_string_lossy(), p),
    )
    .map_err(|e| e.to_string())?;
    let start = Instant::now();
    let mut stream = loop {
        match listener.accept() {
            Ok((s, _)) => break s,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                if child.try_wait().map_err(|e| e.to_string())?.is_some()
                    || start.elapsed() > Duration::from_secs(30)
                {
                    return Err("socket receiver did not connect".into());
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            Err(e) => return Err(e.to_string()),
        }
    };
    let _ = std::fs::remove_file(&path);
    stream.set_nonblocking(false).map_err(|e| e.to_string())?;
    let mut buf = vec![PointXYZRGB::default(); p.points];
    let mut pacer = Pacer::new(p.rate_hz);
    for k in 0..p.messages + WARMUP {
        pacer.wait();
        for (i, slot) in buf.iter_mut().enumerate() {
            *slot = bench_point(i, k);
        }
        let mut header = [0u8; 16];
        header[..8].copy_from_slice(&(k as u64).to_le_bytes());
        header[8..].copy_from_slice(&monotonic_ns().to_le_bytes());
        stream
            .write_all(&header)
            .and_then(|()| stream.write_all(as_bytes_mut(&mut buf)))
            .map_err(|e| format!("socket send: {e}"))?;
    }
    drop(stream);
    collect_peer(child, "socket")
}

/// The receiving side, run as `autodidact bench ipc-peer`; prints a [`PeerResult`] as JSON.
pub fn run_peer(mode: &str, endpoint: &str, points: usize, total: usize) -> Result<(), String> {
    let mut result = PeerResult {
        recv_ns: Vec::with_capacity(total),
        done_ns: Vec::with_capacity(total),
        first_recv_ns: 0,
        last_done_ns: 0,
        checksum: 0.0,
    };
    let record = |k: usize, sent: u64, recv: u64, sum: f64, r: &mut PeerResult| {
        let done = monotonic_ns();
        r.checksum += sum;
        if k >= WARMUP {
            if r.recv_ns.is_empty() {
                r.first_recv_ns = recv;
            }
            r.recv_ns.push(recv.saturating_sub(sent));
            r.done_ns.push(done.saturating_sub(sent));
            r.last_done_ns = done;
        }
    };
    match mode {
        "zero-copy" => {
            let cfg = bench_transport(endpoint, points);
            let t = Transport::open("bench_sub", &cfg).map_err(|e| e.to_string())?;
            let sub = CloudSubscriber::<CloudHeader>::new(&t, SERVICE, Duration::from_secs(30))
                .map_err(|e| e.to_string())?;
            let mut k = 0;
            while k < total {
                match sub
                    .recv_timeout(Duration::from_secs(30))
                    .map_err(|e| e.to_string())?
                {
                    Recv::Data(s) => {
                        let recv = s.received_ns();
                        let sent = s
                            .header()
                            .stamps
                            .get(StageId::Tool)
                            .map(|st| st.out_ns)
                            .ok_or("cloud without a send stamp")?;
                        let sum: f64 = s.points().iter().map(|p| f64::from(p.z)).sum();
                        record(s.header().sequence as usize, sent, recv, sum, &mut result);
                        k += 1;
                    }
                    Recv::Timeout => {
                        return Err(format!("zero-copy: only {k} of {total} messages arrived"));
                    }
                    Recv::Terminated => return Err("terminated".into()),
                }
            }
        }
        "uds" => {
            let mut stream =
                UnixStream::connect(endpoint).map_err(|e| format!("{endpoint}: {e}"))?;
            let mut buf = vec![PointXYZRGB::default(); points];
            let mut header = [0u8; 16];
            for _ in 0..total {
                stream
                    .read_exact(&mut header)
                    .and_then(|()| stream.read_exact(as_bytes_mut(&mut buf)))
                    .map_err(|e| format!("socket receive: {e}"))?;
                let recv = monotonic_ns();
                let k = u64::from_le_bytes(header[..8].try_into().unwrap()) as usize;
                let sent = u64::from_le_bytes(header[8..].try_into().unwrap());
                let sum: f64 = buf.iter().map(|p| f64::from(p.z)).sum();
                record(k, sent, recv, sum, &mut result);
            }
        }
        other => return Err(format!("unknown mode {other:?} (zero-copy, uds)")),
    }
    println!(
        "{}",
        serde_json::to_string(&result).map_err(|e| e.to_string())?
    );
    Ok(())
}

/// The human-readable table of one or more runs.
pub fn print_table(reports: &[BenchReport]) {
    let ms = |us: f64| us / 1000.0;
    for r in reports {
        println!(
            "{} points ({:.1} MB) per message, {} messages {}, two processes",
            r.points,
            (r.points * 16) as f64 / 1e6,
            r.messages,
            if r.rate_hz > 0.0 {
                format!("at {} Hz", r.rate_hz)
            } else {
                "as fast as possible".into()
            }
        );
        println!(
            "  {:<12} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>9}",
            "path (ms)",
            "recv p50",
            "recv p99",
            "recv max",
            "done p50",
            "done p99",
            "done max",
            "msgs/s"
        );
        for (name, f) in [("zero-copy", &r.zero_copy), ("unix socket", &r.uds)] {
            println!(
                "  {:<12} {:>10.3} {:>10.3} {:>10.3} {:>10.3} {:>10.3} {:>10.3} {:>9.0}",
                name,
                ms(f.recv_p50_us),
                ms(f.recv_p99_us),
                ms(f.recv_max_us),
                ms(f.done_p50_us),
                ms(f.done_p99_us),
                ms(f.done_max_us),
                f.msgs_per_s
            );
        }
        println!(
            "  socket / zero-copy: recv p50 {:.1}x, done p50 {:.1}x\n",
            r.recv_p50_ratio, r.done_p50_ratio
        );
    }
}
