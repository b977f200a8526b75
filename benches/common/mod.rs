//! What the benches share: one criterion configuration (small samples, a few seconds per benchmark) and an
//! optional CPU-time clock.
//!
//! `VEACH_BENCH_CLOCK=cpu cargo bench …` measures the **CPU time of the whole process** (all threads,
//! `CLOCK_PROCESS_CPUTIME_ID`) instead of wall time, so throughputs read "per CPU-second". On a machine
//! shared with other work that figure is far steadier than wall time; with 2 threads it is the throughput per
//! core actually used, so comparing it with the 1-thread figure shows the cost of running in parallel
//! (contention, idle spinning), not the speed-up. Those results are kept under group names ending in
//! `-cpu`, apart from the wall-time ones.
use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::Criterion;
use std::time::Duration;

/// True when `VEACH_BENCH_CLOCK=cpu`.
pub fn cpu_clock() -> bool {
    std::env::var("VEACH_BENCH_CLOCK").is_ok_and(|v| v == "cpu")
}

/// `name`, or `name-cpu` under the CPU clock.
pub fn group_name(name: &str) -> String {
    if cpu_clock() {
        format!("{name}-cpu")
    } else {
        name.to_string()
    }
}

/// The shared settings; command-line arguments (e.g. `--sample-size`, `--measurement-time`) override them.
/// No plots: veach enables plotters' `ab_glyph` text backend, which has no font registered in a bench
/// process, so criterion's plotting would panic (`FontUnavailable`); the figures are in the console output
/// and in `target/criterion/*/new/estimates.json`.
pub fn config<M: Measurement>(c: Criterion<M>) -> Criterion<M> {
    c.sample_size(10)
        .without_plots()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .configure_from_args()
}

/// Process CPU time as a criterion measurement (values in nanoseconds, formatted like wall time).
#[derive(Default)]
pub struct CpuTime;

/// Lends its nanosecond formatter to [`CpuTime`].
static WALL: WallTime = WallTime;

#[cfg(not(unix))]
fn process_cpu_time() -> Duration {
    panic!("VEACH_BENCH_CLOCK=cpu needs a Unix system (clock_gettime)")
}

#[cfg(unix)]
fn process_cpu_time() -> Duration {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec and the clock id is a constant the platform defines.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_PROCESS_CPUTIME_ID) failed");
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

impl Measurement for CpuTime {
    type Intermediate = Duration;
    type Value = Duration;

    fn start(&self) -> Duration {
        process_cpu_time()
    }

    fn end(&self, start: Duration) -> Duration {
        process_cpu_time().saturating_sub(start)
    }

    fn add(&self, a: &Duration, b: &Duration) -> Duration {
        *a + *b
    }

    fn zero(&self) -> Duration {
        Duration::ZERO
    }

    fn to_f64(&self, v: &Duration) -> f64 {
        v.as_nanos() as f64
    }

    fn formatter(&self) -> &dyn ValueFormatter {
        WALL.formatter()
    }
}

/// `fn main` of a bench: runs the bench functions under the clock `VEACH_BENCH_CLOCK` asks for. Each
/// function is generic over the measurement: `fn f<M: Measurement>(c: &mut Criterion<M>)`.
macro_rules! bench_main {
    ($($bench:path),+ $(,)?) => {
        fn main() {
            if common::cpu_clock() {
                let mut c = common::config(
                    criterion::Criterion::default().with_measurement(common::CpuTime),
                );
                $($bench(&mut c);)+
                c.final_summary();
            } else {
                let mut c = common::config(criterion::Criterion::default());
                $($bench(&mut c);)+
                c.final_summary();
            }
        }
    };
}
