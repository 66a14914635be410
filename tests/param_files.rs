//! Hostile parameter files against the real binary (issue 16 item 3): `/dev/zero`, a FIFO
//! with no writer, an alias fan-out ("billion laughs") and a file past 1 MiB are each
//! refused naming the file, quickly and in little memory. The figures (time, peak RSS)
//! are printed for docs/hostile-input.md: `cargo test --test param_files -- --nocapture`.

mod common;

use std::os::unix::process::ExitStatusExt;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Runs `arm8r node --params-file <file>`; returns (exit status, stderr, wall time, peak
/// RSS [MiB]). Killed after 20 s (a FIFO that blocks start-up never returns by itself).
fn refuse(file: &str) -> (std::process::ExitStatus, String, Duration, f64) {
    let err_path = std::env::temp_dir().join(format!(
        "arm8r-param-files-{}-{}.err",
        std::process::id(),
        file.replace('/', "_")
    ));
    let t0 = Instant::now();
    // Reaped by wait4 below (which also gives the peak RSS), not by Child::wait.
    #[allow(clippy::zombie_processes)]
    let mut child = Command::new(env!("CARGO_BIN_EXE_arm8r"))
        .args(["node", "--params-file", file])
        .current_dir(common::root())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("ROS_DOMAIN_ID", "231")
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .expect("arm8r runs");
    let pid = child.id() as libc::pid_t;
    let (mut status, mut usage) = (0, unsafe { std::mem::zeroed::<libc::rusage>() });
    loop {
        // SAFETY: `pid` is our child; status and usage are valid to write.
        let r = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
        if r == pid {
            break;
        }
        if t0.elapsed() > Duration::from_secs(20) {
            child.kill().unwrap();
            // SAFETY: as above, now waiting for the killed child.
            unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let took = t0.elapsed();
    let stderr = std::fs::read_to_string(&err_path).unwrap();
    let _ = std::fs::remove_file(&err_path);
    (
        std::process::ExitStatus::from_raw(status),
        stderr,
        took,
        usage.ru_maxrss as f64 / 1024.0,
    )
}

fn dir() -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("arm8r-param-files-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 600 kB fan-out: ten anchored lists, each of 12,000 aliases of the one before
/// (10^30 scalars if expanded).
fn alias_fan_out() -> String {
    let mut text = String::from("/**:\n  ros__parameters:\n    a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1]\n");
    for k in 1..10 {
        let items = vec![format!("*a{}", k - 1); 12_000].join(", ");
        text += &format!("    a{k}: &a{k} [{items}]\n");
    }
    text
}

#[test]
fn hostile_parameter_files_are_refused_quickly_naming_the_file() {
    let d = dir();
    let fifo = d.join("fifo.yaml");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a valid path; a FIFO nobody writes to.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let aliases = d.join("aliases.yaml");
    let text = alias_fan_out();
    assert!(
        text.len() > 500_000 && text.len() < 1 << 20,
        "{}",
        text.len()
    );
    std::fs::write(&aliases, text).unwrap();
    let big = d.join("big.yaml");
    let mut text = String::from("/**:\n  ros__parameters:\n    rate_hz: 100.0\n");
    text += &"# padding\n".repeat(510_000);
    std::fs::write(&big, text).unwrap();

    let cases = [
        ("/dev/zero".to_string(), "not a regular file"),
        (fifo.display().to_string(), "not a regular file"),
        (aliases.display().to_string(), "alias"),
        (
            big.display().to_string(),
            "bytes; a parameter file has at most 1048576",
        ),
    ];
    for (file, reason) in &cases {
        let (status, stderr, took, rss) = refuse(file);
        println!(
            "{file}: exit {:?}, {:.0} ms, peak RSS {rss:.1} MiB: {}",
            status.code(),
            took.as_secs_f64() * 1e3,
            stderr.lines().last().unwrap_or("")
        );
        assert_eq!(status.code(), Some(1), "{file}: {stderr}");
        assert!(
            stderr.contains(&format!("{file}: ")) && stderr.contains(reason),
            "{file}: {stderr}"
        );
        // Memory is deterministic enough to bound here (time is the figure's business;
        // the 20 s kill above catches a read that never ends).
        assert!(rss < 50.0, "{file}: peak RSS {rss:.1} MiB");
        assert!(took < Duration::from_secs(20), "{file}: {took:?}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}
