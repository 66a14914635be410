//! Optional real-time scheduling of the control thread, as ros2_control's
//! `thread_priority` and `lock_memory`: `SCHED_FIFO` at `realtime.priority` (0 = off) and
//! `mlockall` with `realtime.lock_memory`. Both are off by default; where the process may
//! not use them (no `CAP_SYS_NICE` / `rtprio` limit, a low `memlock` limit) the node warns,
//! naming the setting and the errno, and runs on without.

use std::io;

/// What was asked and what the kernel granted.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RealtimeOutcome {
    /// `SCHED_FIFO` priority in force on the calling thread (0: normal scheduling).
    pub priority: i32,
    /// Whether the process's memory is locked.
    pub memory_locked: bool,
    /// One warning per refused request.
    pub warnings: Vec<String>,
}

/// The symbolic name of an errno value (the ones these calls return), for the warning.
fn errno_name(e: &io::Error) -> &'static str {
    match e.raw_os_error() {
        Some(libc::EPERM) => "EPERM",
        Some(libc::EINVAL) => "EINVAL",
        Some(libc::ENOMEM) => "ENOMEM",
        Some(libc::EAGAIN) => "EAGAIN",
        Some(libc::ESRCH) => "ESRCH",
        _ => "errno",
    }
}

/// Puts the calling thread on `SCHED_FIFO` at `priority` (if > 0) and locks the process's
/// memory (if `lock_memory`), returning what held and a warning for what did not.
///
/// # Examples
/// ```
/// // Nothing asked, nothing done.
/// let out = arm8r::node::realtime::apply(0, false);
/// assert_eq!((out.priority, out.memory_locked), (0, false));
/// assert!(out.warnings.is_empty());
/// ```
pub fn apply(priority: i64, lock_memory: bool) -> RealtimeOutcome {
    let mut out = RealtimeOutcome {
        priority: 0,
        memory_locked: false,
        warnings: Vec::new(),
    };
    if priority > 0 {
        // SAFETY: plain syscalls on the calling thread with a valid sched_param.
        let (min, max) = unsafe {
            (
                libc::sched_get_priority_min(libc::SCHED_FIFO),
                libc::sched_get_priority_max(libc::SCHED_FIFO),
            )
        };
        let prio = priority.clamp(min as i64, max as i64) as i32;
        let param = libc::sched_param {
            sched_priority: prio,
        };
        // SAFETY: as above; pthread_self() is always a valid thread.
        let rc =
            unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
        if rc == 0 {
            out.priority = prio;
            if prio as i64 != priority {
                out.warnings.push(format!(
                    "realtime.priority {priority}: SCHED_FIFO allows {min}..={max}, using {prio}"
                ));
            }
        } else {
            let e = io::Error::from_raw_os_error(rc);
            out.warnings.push(format!(
                "realtime.priority {priority}: SCHED_FIFO refused ({}: {e}); the control thread \
                 runs at normal priority (needs CAP_SYS_NICE or an rtprio limit, e.g. \
                 /etc/security/limits.conf '@realtime - rtprio 99')",
                errno_name(&e)
            ));
        }
    }
    if lock_memory {
        // SAFETY: mlockall takes flags only.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
            out.memory_locked = true;
        } else {
            let e = io::Error::last_os_error();
            out.warnings.push(format!(
                "realtime.lock_memory true: mlockall refused ({}: {e}); memory stays pageable \
                 (needs CAP_IPC_LOCK or a memlock limit above the node's size, e.g. \
                 '@realtime - memlock unlimited')",
                errno_name(&e)
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The calling thread's scheduling policy and priority.
    fn current() -> (i32, i32) {
        let mut policy = 0;
        let mut param = libc::sched_param { sched_priority: 0 };
        // SAFETY: valid out-pointers; pthread_self() is always a valid thread.
        unsafe { libc::pthread_getschedparam(libc::pthread_self(), &mut policy, &mut param) };
        (policy, param.sched_priority)
    }

    /// Drops `cap` from the calling thread's effective capabilities (Linux keeps them
    /// per thread), so a privileged test run sees what an unprivileged user does.
    fn drop_capability(cap: u32) {
        #[repr(C)]
        struct Header {
            version: u32,
            pid: i32,
        }
        #[repr(C)]
        #[derive(Clone, Copy, Default)]
        struct Data {
            effective: u32,
            permitted: u32,
            inheritable: u32,
        }
        let mut h = Header {
            version: 0x2008_0522, // _LINUX_CAPABILITY_VERSION_3
            pid: 0,
        };
        let mut d = [Data::default(); 2];
        // SAFETY: capget/capset with a v3 header and two data words, as the ABI asks.
        unsafe {
            assert_eq!(libc::syscall(libc::SYS_capget, &mut h, d.as_mut_ptr()), 0);
            d[(cap / 32) as usize].effective &= !(1 << (cap % 32));
            assert_eq!(libc::syscall(libc::SYS_capset, &mut h, d.as_ptr()), 0);
        }
    }

    const CAP_IPC_LOCK: u32 = 14;
    const CAP_SYS_NICE: u32 = 23;

    #[test]
    fn refusals_name_the_setting_and_the_errno() {
        let out = std::thread::spawn(|| {
            drop_capability(CAP_SYS_NICE);
            drop_capability(CAP_IPC_LOCK);
            // No rtprio or memlock allowance either (soft limits, put back at once), so
            // both requests fail wherever the test runs.
            let limits = [libc::RLIMIT_RTPRIO, libc::RLIMIT_MEMLOCK];
            let mut old = [libc::rlimit {
                rlim_cur: 0,
                rlim_max: 0,
            }; 2];
            for (r, o) in limits.iter().zip(&mut old) {
                let zero = |max| libc::rlimit {
                    rlim_cur: 0,
                    rlim_max: max,
                };
                // SAFETY: valid rlimit pointers.
                unsafe {
                    libc::getrlimit(*r, o);
                    libc::setrlimit(*r, &zero(o.rlim_max));
                }
            }
            let out = apply(50, true);
            for (r, o) in limits.iter().zip(&old) {
                // SAFETY: as above.
                unsafe { libc::setrlimit(*r, o) };
            }
            (out, current())
        })
        .join()
        .unwrap();
        let (out, now) = out;
        assert_eq!((out.priority, out.memory_locked), (0, false), "{out:?}");
        assert_eq!(now.0, libc::SCHED_OTHER);
        assert_eq!(out.warnings.len(), 2, "{out:?}");
        let (fifo, lock) = (&out.warnings[0], &out.warnings[1]);
        assert!(
            fifo.starts_with("realtime.priority 50: SCHED_FIFO refused (EPERM"),
            "{fifo}"
        );
        assert!(
            lock.starts_with("realtime.lock_memory true: mlockall refused (E"),
            "{lock}"
        );
        assert!(lock.contains("EPERM") || lock.contains("ENOMEM"), "{lock}");
    }

    #[test]
    fn a_refused_or_granted_priority_is_reported_and_matches_the_kernel() {
        // On a thread of its own, so a granted SCHED_FIFO does not outlive the test.
        let (out, now) = std::thread::spawn(|| (apply(10, false), current()))
            .join()
            .unwrap();
        if out.priority == 0 {
            assert_eq!(now.0, libc::SCHED_OTHER);
            assert_eq!(out.warnings.len(), 1, "{out:?}");
            let w = &out.warnings[0];
            assert!(
                w.contains("realtime.priority 10") && w.contains("SCHED_FIFO refused"),
                "{w}"
            );
            assert!(
                w.contains("EPERM") || w.contains("EINVAL") || w.contains("errno"),
                "{w}"
            );
        } else {
            assert_eq!(now, (libc::SCHED_FIFO, 10));
            assert!(out.warnings.is_empty(), "{out:?}");
        }
        // The test thread itself was never touched.
        assert_eq!(current().0, libc::SCHED_OTHER);
    }

    #[test]
    fn priorities_beyond_the_kernels_range_are_clamped_or_refused() {
        let out = std::thread::spawn(|| apply(1000, false)).join().unwrap();
        assert!(out.priority <= 99);
        assert_eq!(out.warnings.len(), 1, "{out:?}");
        assert!(
            out.warnings[0].contains("realtime.priority 1000"),
            "{out:?}"
        );
    }
}
