//! The servo line paced in real time on its own thread (decision 0148).
//!
//! `LineThread::spawn` runs `cycle(t, k)` at `t0 + k * period_s` of line time, sleeping to
//! each absolute deadline (`Instant`s from one start, so no drift accumulates). A cycle
//! that ends more than a whole period late does not make the thread catch up in a burst:
//! the missed deadlines are skipped and counted. The thread ends when asked to (`stop`,
//! or the handle dropped), when a cycle returns an error, or when a cycle panics; `stop`
//! joins it and hands back why it ended, a panic as an error message (never unwinding
//! into the caller).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// State one Python object owns and the line's thread shares.
pub type Shared<T> = Arc<Mutex<T>>;

/// `m` locked. A lock poisoned by a panicking cycle is taken as it is: the thread that
/// panicked has ended and reported it, and the state is what that cycle left.
pub fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Counters the thread keeps, readable while it runs.
#[derive(Debug, Default)]
pub struct Pace {
    /// Cycles run.
    pub cycles: AtomicU64,
    /// Deadlines skipped because a cycle ended more than a period late.
    pub skipped: AtomicU64,
}

pub struct LineThread {
    stop: Arc<AtomicBool>,
    pub pace: Arc<Pace>,
    handle: Option<JoinHandle<Result<(), String>>>,
}

impl LineThread {
    /// Start the thread: `cycle(t, k)` for k = 0, 1, ... at line time `t = t0 + k *
    /// period_s`, the k-th at `period_s * k` after now. `period_s` must be positive and
    /// finite (the caller checks).
    pub fn spawn<F>(period_s: f64, t0: f64, mut cycle: F) -> std::io::Result<Self>
    where
        F: FnMut(f64, u64) -> Result<(), String> + Send + 'static,
    {
        let stop = Arc::new(AtomicBool::new(false));
        let pace = Arc::new(Pace::default());
        let (stop_in, pace_in) = (stop.clone(), pace.clone());
        let period = Duration::from_secs_f64(period_s);
        let handle = std::thread::Builder::new()
            .name("eica-servo-line".into())
            .spawn(move || {
                let start = Instant::now();
                let mut k: u64 = 0;
                while !stop_in.load(Ordering::Acquire) {
                    let t = t0 + k as f64 * period_s;
                    match catch_unwind(AssertUnwindSafe(|| cycle(t, k))) {
                        Ok(Ok(())) => {}
                        Ok(Err(e)) => return Err(e),
                        Err(panic) => return Err(panic_message(panic.as_ref())),
                    }
                    pace_in.cycles.fetch_add(1, Ordering::Relaxed);
                    k += 1;
                    let late = start.elapsed().saturating_sub(period.mul_f64(k as f64));
                    if late > period {
                        let skip = (late.as_secs_f64() / period_s) as u64;
                        k += skip;
                        pace_in.skipped.fetch_add(skip, Ordering::Relaxed);
                    }
                    let deadline = start + period.mul_f64(k as f64);
                    std::thread::sleep(deadline.saturating_duration_since(Instant::now()));
                }
                Ok(())
            })?;
        Ok(LineThread {
            stop,
            pace,
            handle: Some(handle),
        })
    }

    /// The thread has ended (asked to, or by an error or panic).
    pub fn finished(&self) -> bool {
        self.handle.as_ref().is_none_or(JoinHandle::is_finished)
    }

    /// Ask the thread to end and wait for it (at most a period and a cycle): Ok, or why it
    /// had ended before. A second call returns Ok.
    pub fn stop(&mut self) -> Result<(), String> {
        self.stop.store(true, Ordering::Release);
        match self.handle.take() {
            None => Ok(()),
            Some(h) => h
                .join()
                .unwrap_or_else(|panic| Err(panic_message(panic.as_ref()))),
        }
    }
}

impl Drop for LineThread {
    fn drop(&mut self) {
        let _ = self.stop();
    }
}

fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    let what = panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".into());
    format!("the servo line's thread panicked: {what}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::mpsc;

    /// Wait (10 s at most) for the thread to end by itself.
    fn wait_finished(line: &LineThread) {
        for _ in 0..10_000 {
            if line.finished() {
                return;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        panic!("the line's thread did not end");
    }

    #[test]
    fn cycles_run_at_line_times_from_t0_until_stopped() {
        let (tx, rx) = mpsc::channel();
        let mut line = LineThread::spawn(0.001, 10.0, move |t, k| {
            tx.send((t, k)).map_err(|e| e.to_string())
        })
        .unwrap();
        let got: Vec<(f64, u64)> = (0..5).map(|_| rx.recv().unwrap()).collect();
        assert_eq!(line.stop(), Ok(()));
        assert!(line.finished());
        // k rises (skips only on a late cycle); t follows k exactly
        assert_eq!(got[0], (10.0, 0));
        for w in got.windows(2) {
            assert!(w[1].1 > w[0].1);
        }
        for (t, k) in got {
            assert_eq!(t, 10.0 + k as f64 * 0.001);
        }
        assert_eq!(line.stop(), Ok(()), "a second stop is harmless");
    }

    #[test]
    fn an_error_ends_the_thread_and_stop_hands_it_back() {
        // counted here: k may skip deadlines on a loaded machine
        let mut calls = 0;
        let mut line = LineThread::spawn(0.001, 0.0, move |_, _| {
            calls += 1;
            if calls == 4 {
                Err("bad cycle".into())
            } else {
                Ok(())
            }
        })
        .unwrap();
        wait_finished(&line);
        assert_eq!(line.pace.cycles.load(Ordering::Relaxed), 3);
        assert_eq!(line.stop(), Err("bad cycle".into()));
    }

    #[test]
    fn a_panic_becomes_an_error_not_an_unwind() {
        let mut line = LineThread::spawn(0.001, 0.0, |_, _| panic!("boom")).unwrap();
        wait_finished(&line);
        assert_eq!(
            line.stop(),
            Err("the servo line's thread panicked: boom".into())
        );
    }

    #[test]
    fn a_late_cycle_skips_the_deadlines_it_missed() {
        let (tx, rx) = mpsc::channel();
        let mut line = LineThread::spawn(0.001, 0.0, move |_, k| {
            if k == 0 {
                std::thread::sleep(Duration::from_millis(20));
            }
            tx.send(k).map_err(|e| e.to_string())
        })
        .unwrap();
        let (first, second) = (rx.recv().unwrap(), rx.recv().unwrap());
        line.stop().unwrap();
        assert_eq!(first, 0);
        assert!(
            second >= 19,
            "resumed at the present deadline, got k = {second}"
        );
        assert!(line.pace.skipped.load(Ordering::Relaxed) >= second - 1);
    }

    #[test]
    fn dropping_the_handle_stops_the_thread() {
        let (tx, rx) = mpsc::channel::<()>();
        let line = LineThread::spawn(0.001, 0.0, move |_, _| {
            tx.send(()).map_err(|e| e.to_string())
        })
        .unwrap();
        rx.recv().unwrap();
        drop(line);
        // the thread has been joined: its sender is gone, so the channel ends
        while rx.recv().is_ok() {}
    }
}
