//! The real-time loop's side threads: everything that can block or fail
//! and is not the robot link (the flight recording and the status lines)
//! runs here, so a full disk, a slow disk or a full stderr pipe never
//! stalls or stops the control loop.
//!
//! The loop hands plain values over bounded lock-free queues
//! ([`crossbeam_queue::ArrayQueue`]): a push neither allocates nor makes a
//! system call, and when a queue is full the value is dropped and counted.
//! Two threads, so that a blocked stderr cannot hold up the recording:
//!
//! - the recorder writes records to the file; on its first I/O error it
//!   stops writing (the file keeps every whole record written before it, and
//!   [`super::recorder::read`] drops a trailing partial one) and reports the
//!   error once;
//! - the printer formats and prints status lines and notices; a failed or
//!   blocked write only delays or loses lines.
//!
//! What a stop leaves on disk: on a clean stop (signal, tick limit) every
//! record the queue accepted, unless the writes are blocked (then the stop
//! waits a bounded time and says what is lost); on a kill or a crash, the
//! records up to the recorder's last flush, which it does whenever its
//! queue runs empty (in practice all but the last few milliseconds).

use std::io::Write;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_queue::ArrayQueue;

use super::recorder::{Record, Recorder};

/// Records the queue holds (at 50 Hz, 80 s; about 2.9 MB).
pub const RECORD_QUEUE: usize = 4096;
/// Lines the printer's queue holds.
pub const LINE_QUEUE: usize = 64;

/// Bits of [`crate::messages::TelemetryMsg::io_status`].
pub mod io_status {
    /// The recording failed (I/O error); no records are written any more.
    pub const RECORDING_FAILED: u8 = 1;
    /// Records were dropped (queue full or recording failed).
    pub const RECORDS_DROPPED: u8 = 2;
    /// Status lines were dropped (the printer is blocked or slow).
    pub const LINES_DROPPED: u8 = 4;
    /// Receiving `robot/objects` or `robot/teleop` failed at least once (the
    /// last values are kept).
    pub const INPUT_FAILED: u8 = 8;
    /// Publishing telemetry failed at least once.
    pub const TELEMETRY_FAILED: u8 = 16;
}

/// One status line's numbers (formatted on the printer thread).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StatusLine {
    /// Ticks run.
    pub ticks: u64,
    /// Mode name.
    pub mode: &'static str,
    /// Running expert's name (`-`: none).
    pub expert: &'static str,
    /// Tick latency since the last line, ns.
    pub p50_ns: u64,
    /// 99th percentile, ns.
    pub p99_ns: u64,
    /// Maximum, ns.
    pub max_ns: u64,
    /// Free-run deadlines missed so far.
    pub deadline_misses: u64,
    /// Faults so far.
    pub faults: u64,
    /// Expert switches so far.
    pub expert_switches: u64,
    /// Seconds since the last line.
    pub window_s: f32,
}

/// What the printer prints.
#[derive(Debug)]
enum Line {
    /// A status line and the records dropped so far.
    Status(StatusLine, u64),
    /// A fixed notice from the loop (no allocation there).
    Notice(&'static str),
    /// A message from the recorder thread.
    Text(String),
}

fn print(line: &Line) {
    let mut err = std::io::stderr().lock();
    // Errors (closed stderr) are ignored: nothing depends on these lines.
    let _ = match line {
        Line::Status(s, records_dropped) => writeln!(
            err,
            "tick {}: mode {}, expert {}, latency p50 {:.1} us p99 {:.1} us max {:.1} us, misses {}, faults {}, switches {}{} ({:.1} s)",
            s.ticks,
            s.mode,
            s.expert,
            s.p50_ns as f64 / 1e3,
            s.p99_ns as f64 / 1e3,
            s.max_ns as f64 / 1e3,
            s.deadline_misses,
            s.faults,
            s.expert_switches,
            if *records_dropped > 0 { format!(", records dropped {records_dropped}") } else { String::new() },
            s.window_s,
        ),
        Line::Notice(n) => writeln!(err, "{n}"),
        Line::Text(t) => writeln!(err, "{t}"),
    };
}

struct Shared {
    records: ArrayQueue<Record>,
    lines: ArrayQueue<Line>,
    stop: AtomicBool,
    recording_failed: AtomicBool,
    records_written: AtomicU64,
}

/// What the side threads did, at the end of a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SideReport {
    /// Records known to be in the file (flushed to it).
    pub records_written: u64,
    /// Records dropped (queue full or recording failed).
    pub records_dropped: u64,
    /// Status lines and notices dropped.
    pub lines_dropped: u64,
    /// The recording's I/O error, if it failed.
    pub recording_error: Option<String>,
}

/// The loop's end of the side threads. Every method the loop calls per
/// tick is allocation-free and never blocks.
pub struct Side {
    shared: Arc<Shared>,
    recorder: Option<JoinHandle<Option<String>>>,
    printer: Option<JoinHandle<()>>,
    records_dropped: u64,
    lines_dropped: u64,
    io_status: u8,
}

impl Side {
    /// Starts the threads; `recorder` is the open recording, if any.
    pub fn start(recorder: Option<Recorder>) -> std::io::Result<Self> {
        let shared = Arc::new(Shared {
            records: ArrayQueue::new(RECORD_QUEUE),
            lines: ArrayQueue::new(LINE_QUEUE),
            stop: AtomicBool::new(false),
            recording_failed: AtomicBool::new(false),
            records_written: AtomicU64::new(0),
        });
        let recorder = match recorder {
            Some(r) => {
                let s = Arc::clone(&shared);
                Some(std::thread::Builder::new().name("scoop-recorder".into()).spawn(move || record_loop(&s, r))?)
            }
            None => None,
        };
        let s = Arc::clone(&shared);
        let printer = Some(std::thread::Builder::new().name("scoop-printer".into()).spawn(move || print_loop(&s))?);
        Ok(Self { shared, recorder, printer, records_dropped: 0, lines_dropped: 0, io_status: 0 })
    }

    /// Hands a record to the recorder (dropped and counted if its queue is
    /// full or the recording failed). No-op without a recording.
    pub fn record(&mut self, r: Record) {
        if self.recorder.is_none() {
            return;
        }
        if self.shared.recording_failed.load(Ordering::Relaxed) || self.shared.records.push(r).is_err() {
            self.drop_record();
        }
    }

    fn drop_record(&mut self) {
        if self.records_dropped == 0 {
            self.notice("recording: a record was dropped (the writer is behind or failed); the controller goes on, drops are counted");
        }
        self.records_dropped += 1;
        self.io_status |= io_status::RECORDS_DROPPED;
    }

    /// Hands a status line to the printer (dropped and counted if it is
    /// behind).
    pub fn status(&mut self, s: StatusLine) {
        self.push(Line::Status(s, self.records_dropped));
    }

    /// Hands a fixed notice to the printer.
    pub fn notice(&mut self, n: &'static str) {
        self.push(Line::Notice(n));
    }

    fn push(&mut self, l: Line) {
        if self.shared.lines.push(l).is_err() {
            self.lines_dropped += 1;
            self.io_status |= io_status::LINES_DROPPED;
        }
    }

    /// Marks an [`io_status`] condition (reported in telemetry).
    pub fn flag(&mut self, bit: u8) {
        self.io_status |= bit;
    }

    /// [`io_status`] bits so far.
    pub fn io_status(&self) -> u8 {
        self.io_status
            | if self.shared.recording_failed.load(Ordering::Relaxed) { io_status::RECORDING_FAILED } else { 0 }
    }

    /// Records dropped so far.
    pub fn records_dropped(&self) -> u64 {
        self.records_dropped
    }

    /// Stops the threads: the recorder writes what its queue holds and
    /// flushes, the printer prints its queue; each gets up to `wait`. A
    /// thread blocked longer (a write to a stalled pipe or disk, a full
    /// stderr) is left behind, not waited for: its records count as
    /// dropped and the report says so.
    pub fn finish(mut self, wait: Duration) -> SideReport {
        self.shared.stop.store(true, Ordering::Release);
        let deadline = Instant::now() + wait;
        let recording_error = match self.recorder.take().map(|h| join_by(h, deadline)) {
            None => None,
            Some(Some(Ok(e))) => e,
            Some(Some(Err(_))) => Some("the recorder thread panicked".into()),
            Some(None) => Some(format!(
                "the recording's writes were still blocked {} ms after the stop; its last records are lost",
                wait.as_millis()
            )),
        };
        if let Some(h) = self.printer.take() {
            let _ = join_by(h, deadline + Duration::from_millis(50));
        }
        SideReport {
            records_written: self.shared.records_written.load(Ordering::Acquire),
            records_dropped: self.records_dropped + self.shared.records.len() as u64,
            lines_dropped: self.lines_dropped,
            recording_error,
        }
    }
}

/// Joins `h` if it finishes by `deadline`; `None` if it is still running.
fn join_by<T>(h: JoinHandle<T>, deadline: Instant) -> Option<std::thread::Result<T>> {
    h.thread().unpark();
    while !h.is_finished() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(1));
    }
    h.is_finished().then(|| h.join())
}

/// The recorder thread: writes until stopped and drained; flushes whenever
/// the queue runs empty. Returns the I/O error that stopped the recording.
fn record_loop(s: &Shared, mut rec: Recorder) -> Option<String> {
    let mut error: Option<String> = None;
    // Records handed to the file's buffer since its last successful flush:
    // they count as written once a flush has put them in the file.
    let mut pending = 0u64;
    let flush = |rec: &mut Recorder, pending: &mut u64, error: &mut Option<String>| match rec.flush() {
        Ok(()) => {
            s.records_written.fetch_add(core::mem::take(pending), Ordering::Release);
        }
        Err(e) => *error = Some(fail(s, &e)),
    };
    loop {
        let mut wrote = false;
        while let Some(r) = s.records.pop() {
            if error.is_some() {
                continue;
            }
            match rec.record(&r) {
                Ok(()) => {
                    pending += 1;
                    wrote = true;
                }
                Err(e) => error = Some(fail(s, &e)),
            }
        }
        if !wrote && pending > 0 && error.is_none() {
            flush(&mut rec, &mut pending, &mut error);
        }
        if s.stop.load(Ordering::Acquire) && s.records.is_empty() {
            if error.is_none() {
                flush(&mut rec, &mut pending, &mut error);
            }
            return error;
        }
        if !wrote {
            std::thread::park_timeout(Duration::from_millis(2));
        }
    }
}

/// Marks the recording failed and reports it once; returns the message.
fn fail(s: &Shared, e: &std::io::Error) -> String {
    s.recording_failed.store(true, Ordering::Release);
    let msg = format!(
        "recording: {e}; recording stopped after {} records flushed to the file (it keeps them), the controller goes on",
        s.records_written.load(Ordering::Acquire)
    );
    let _ = s.lines.push(Line::Text(msg.clone()));
    msg
}

fn print_loop(s: &Shared) {
    loop {
        let mut printed = false;
        while let Some(l) = s.lines.pop() {
            print(&l);
            printed = true;
        }
        if s.stop.load(Ordering::Acquire) && s.lines.is_empty() {
            return;
        }
        if !printed {
            std::thread::park_timeout(Duration::from_millis(5));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::recorder::{Header, read};
    use crate::messages::{JointCmdMsg, ObjectsMsg, RobotStateMsg, TeleopMsg};

    fn rec(tick: u64) -> Record {
        Record {
            tick,
            state: RobotStateMsg::ZERO,
            objects: ObjectsMsg::EMPTY,
            teleop: TeleopMsg::IDLE,
            cmd: JointCmdMsg::ZERO,
            latency_ns: 10 * tick,
        }
    }

    fn header() -> Header {
        Header::new("auto", true, Default::default(), "int8")
    }

    #[test]
    fn every_accepted_record_reaches_the_file_in_order() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.rec");
        let mut side = Side::start(Some(Recorder::create(&path, &header()).unwrap())).unwrap();
        for t in 1..=1000 {
            side.record(rec(t));
            if t % 100 == 0 {
                std::thread::sleep(Duration::from_millis(3));
            }
        }
        let dropped = side.records_dropped();
        let report = side.finish(Duration::from_millis(100));
        assert_eq!(report.recording_error, None);
        assert_eq!(report.records_written + report.records_dropped, 1000);
        assert_eq!(dropped, report.records_dropped);
        let (_, records) = read(&path).unwrap();
        assert_eq!(records.len() as u64, report.records_written);
        assert!(records.windows(2).all(|w| w[0].tick < w[1].tick), "in order");
    }

    #[test]
    fn a_full_disk_stops_the_recording_not_the_caller() {
        let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else { return };
        drop(full);
        let mut side = Side::start(Some(Recorder::create("/dev/full", &header()).unwrap())).unwrap();
        for t in 1..=200_000 {
            side.record(rec(t));
            if t % 1000 == 0 {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        assert_ne!(side.io_status() & io_status::RECORDING_FAILED, 0);
        let report = side.finish(Duration::from_millis(100));
        let err = report.recording_error.expect("the error is reported");
        assert!(err.contains("No space left"), "{err}");
        assert!(report.records_dropped > 0);
    }

    #[test]
    fn a_stalled_writer_costs_the_caller_nothing_and_the_stop_is_bounded() {
        use std::os::unix::fs::OpenOptionsExt;
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("stalled");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        // A reader that never reads: the pipe fills and the writer blocks.
        let _reader = std::fs::OpenOptions::new().read(true).custom_flags(libc::O_NONBLOCK).open(&fifo).unwrap();
        let mut side = Side::start(Some(Recorder::create(&fifo, &header()).unwrap())).unwrap();
        let n = 3 * RECORD_QUEUE as u64;
        for t in 1..=n {
            side.record(rec(t));
            if t % 500 == 0 {
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        assert!(side.records_dropped() > 0, "the queue filled behind the blocked writer");
        assert_ne!(side.io_status() & io_status::RECORDS_DROPPED, 0);
        let report = side.finish(Duration::from_millis(100));
        let err = report.recording_error.expect("the blocked stop is reported");
        assert!(err.contains("still blocked"), "{err}");
        assert!(report.records_written < n);
    }
}
