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
    refuse_args(&["node", "--params-file", file])
}

/// Runs `arm8r <args>` as [`refuse`] does.
fn refuse_args(args: &[&str]) -> (std::process::ExitStatus, String, Duration, f64) {
    let err_path = std::env::temp_dir().join(format!(
        "arm8r-param-files-{}-{}.err",
        std::process::id(),
        args.join("_")
            .replace('/', "_")
            .chars()
            .take(100)
            .collect::<String>()
    ));
    let t0 = Instant::now();
    // Reaped by wait4 below (which also gives the peak RSS), not by Child::wait.
    #[allow(clippy::zombie_processes)]
    let mut child = Command::new(env!("CARGO_BIN_EXE_arm8r"))
        .args(args)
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

/// A scratch directory of this process for the test `test` alone (the tests run in
/// parallel, and one removes its directory when it is done).
fn dir(test: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("arm8r-param-files-{}-{test}", std::process::id()));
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
    let d = dir("hostile");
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

/// Issue 16 item 6: a 10,000-joint URDF (through the `urdf` parameter) aborted allocating
/// 800 MB, and a URDF of any size was read and parsed whole; 200 kB of `[` (in a parameter file or `simulate --config`) cost 18 s of CPU in
/// the YAML parser before its recursion limit refused it. Each is refused by a check
/// before any parser sees the text: the reasons asserted here are those checks' own
/// ("refused before parsing"), not the parser's.
#[test]
fn a_huge_urdf_and_deep_brackets_are_refused_before_parsing() {
    let d = std::env::temp_dir().join(format!("arm8r-brackets-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let urdf = d.join("big.urdf");
    let mut text = String::from("<robot name=\"big\"><link name=\"l0\"/>");
    for i in 1..=10_000 {
        text += &format!(
            "<link name=\"l{i}\"/><joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{}\"/>\
             <child link=\"l{i}\"/><origin xyz=\"0.001 0 0\"/><axis xyz=\"0 0 1\"/>\
             <limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"1\"/></joint>",
            i - 1
        );
    }
    std::fs::write(&urdf, text + "</robot>").unwrap();
    let urdf_param = format!("urdf:={}", urdf.display());
    // A URDF past MAX_URDF_BYTES (a long comment, so nothing else refuses it): it was
    // read and parsed whole (300 MB: 20 s, 2 GB).
    let long = d.join("long.urdf");
    let text = format!("<robot name=\"x\"><!-- {} --></robot>", "a".repeat(5 << 20));
    std::fs::write(&long, text).unwrap();
    let long_param = format!("urdf:={}", long.display());
    let brackets = d.join("brackets.yaml");
    std::fs::write(&brackets, "[".repeat(200_000)).unwrap();
    let in_value = d.join("in_value.yaml");
    let text = format!(
        "/**:\n  ros__parameters:\n    goal: {}\n",
        "[".repeat(200_000)
    );
    std::fs::write(&in_value, text).unwrap();
    let b = brackets.display().to_string();
    let v = in_value.display().to_string();
    let cases: [(&[&str], &str, &str); 5] = [
        (
            &["node", "--ros-args", "-p", &urdf_param],
            "big.urdf: more than 516 <joint> tags",
            "at most 128 revolute joints",
        ),
        (
            &["node", "--ros-args", "-p", &long_param],
            "long.urdf: 5242913 bytes: a URDF has at most 4194304",
            "refused without reading",
        ),
        (
            &["node", "--params-file", &b],
            "brackets.yaml: nested deeper than 32",
            "refused before parsing",
        ),
        (
            &["node", "--params-file", &v],
            "in_value.yaml: nested deeper than 32",
            "refused before parsing",
        ),
        (
            &["simulate", "--config", &b],
            "brackets.yaml: nested deeper than 32",
            "refused before parsing",
        ),
    ];
    for (args, what, why) in cases {
        let (status, stderr, took, rss) = refuse_args(args);
        println!(
            "{}: exit {:?}, {:.0} ms, peak RSS {rss:.1} MiB: {}",
            args.join(" "),
            status.code(),
            took.as_secs_f64() * 1e3,
            stderr.lines().last().unwrap_or("")
        );
        assert_eq!(status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains(what) && stderr.contains(why),
            "{args:?}: {stderr}"
        );
        assert!(rss < 50.0, "{args:?}: peak RSS {rss:.1} MiB");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// Files where the readers used to disagree (issue 17 item 2): `config/yaml.rs` took the
/// first of `arm8r`, `/arm8r`, `/**` alone, the node merged every matching entry.
const SAME_FILE_CASES: &[(&str, &str)] = &[
    (
        "wildcard_and_name.yaml",
        "/**:\n  ros__parameters:\n    max_steps: 7\narm8r:\n  ros__parameters:\n    eps: 0.5\n",
    ),
    (
        "name_then_wildcard.yaml",
        "arm8r:\n  ros__parameters:\n    eps: 0.5\n    dt: 0.02\n\
         /**:\n  ros__parameters:\n    eps: 0.2\n    tprr: {vmax: 0.3}\n",
    ),
    (
        "every_key_form.yaml",
        "/*:\n  ros__parameters:\n    max_steps: 40\n\
         /**/arm8r:\n  ros__parameters:\n    goal: [2, 1.5]\n\
         /arm8r:\n  ros__parameters:\n    controller: apf\n\
         left/arm8r:\n  ros__parameters:\n    eps: 0.9\n\
         ---\n/**:\n  ros__parameters:\n    max_steps: 41\n",
    ),
];

/// The same parameter file gives the same table to `arm8r simulate --config` (and
/// `compare --config`, `reproduce`: all through `Params::merge_yaml_str`) as to the
/// node's `--params-file` (`node::startup`), over the same defaults: both read it with
/// `arm8r::rcl::RclParams` for the node `/arm8r`.
#[test]
fn one_file_means_the_same_to_the_commands_and_the_node() {
    use arm8r::node::startup;
    use arm8r::rcl::{ParamSource, RclParams};
    use arm8r::{ParamValue, Params};
    let d = dir("same_file");
    for (name, text) in SAME_FILE_CASES {
        let path = d.join(name);
        std::fs::write(&path, text).unwrap();
        // simulate --config: the file over the study's defaults.
        let simulate = Params::from_yaml_file(&path).unwrap();
        // The node's layering, over the same (study) defaults: an empty defaults file.
        let mut cmd = RclParams::new();
        cmd.add_file(text, name).unwrap();
        let node = startup::layered("", &cmd, "/arm8r").unwrap().params;
        let table = |p: &Params| -> Vec<(String, ParamValue)> {
            p.iter().map(|(k, v)| (k.to_string(), v.clone())).collect()
        };
        assert_eq!(table(&simulate), table(&node), "{name}");
        assert_eq!(simulate.settings(), node.settings(), "{name}");
        // Over the node's own defaults, the node's whole start-up path from disk.
        let node = startup::parameters(&[ParamSource::File(path.clone())], "/arm8r")
            .unwrap()
            .params;
        let mut commands = Params::node_default();
        commands.merge_yaml_str(text, name).unwrap();
        assert_eq!(table(&commands), table(&node), "{name}");
        assert_eq!(commands.settings(), node.settings(), "{name}");
    }
    // What the files set, so the equalities above are not between two tables that both
    // ignore the file.
    let p = |text: &str| Params::from_yaml_str(text, "t.yaml").unwrap();
    let wild = p(SAME_FILE_CASES[0].1);
    assert_eq!(wild.get("max_steps"), Some(&ParamValue::Integer(7)));
    assert_eq!(wild.get("eps"), Some(&ParamValue::Double(0.5)));
    // `/**` created after `arm8r` is applied after it.
    let later = p(SAME_FILE_CASES[1].1);
    assert_eq!(later.get("eps"), Some(&ParamValue::Double(0.2)));
    assert_eq!(later.get("dt"), Some(&ParamValue::Double(0.02)));
    assert_eq!(later.get("tprr.vmax"), Some(&ParamValue::Double(0.3)));
    let every = p(SAME_FILE_CASES[2].1);
    assert_eq!(every.get("max_steps"), Some(&ParamValue::Integer(41)));
    assert_eq!(
        every.get("goal"),
        Some(&ParamValue::DoubleArray(vec![2.0, 1.5]))
    );
    assert_eq!(
        every.get("controller"),
        Some(&ParamValue::String("apf".into()))
    );
    assert_eq!(
        every.get("eps"),
        Params::new().get("eps"),
        "left/arm8r is not /arm8r"
    );
}

/// The example end to end: `arm8r simulate --config` with `/**: {max_steps: 7}`
/// and `arm8r: {eps: 0.5}` stops after 7 steps (it ran 136, the `/**` entry ignored).
#[test]
fn simulate_applies_every_matching_entry_of_its_config() {
    let path = dir("simulate_config").join("issue17.yaml");
    std::fs::write(&path, SAME_FILE_CASES[0].1).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_arm8r"))
        .args(["simulate", "--config", path.to_str().unwrap()])
        .current_dir(common::root())
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{text}");
    // The summary's line `steps             7`.
    let steps = text
        .lines()
        .find_map(|l| l.strip_prefix("steps "))
        .map(str::trim);
    assert_eq!(steps, Some("7"), "{text}");
}
