//! Topic-level tests of the node against real peers: Python Cyclone DDS (PyPI `cyclonedds`)
//! and Python iceoryx2 (PyPI `iceoryx2`), plus an independent MCAP reader
//! (`mcap-ros2-support`). The peers are in `tests/peers/`.
//!
//! **Network rule.** Every DDS test runs the node and its peers inside a private network
//! namespace with only loopback up (`unshare -rn`, or `unshare -n` as root where user
//! namespaces are off), both sides bound to loopback, each test on its own domain id; a
//! machine where neither is allowed fails these tests rather than run DDS on a real network.
//! iceoryx2 tests use their own prefix and remove their shared-memory files afterwards.

use demeter::scene::Scene;
use demeter_msgs::std_types::geometry_msgs::{Point, Pose, Twist, Vector3};
use demeter_msgs::{BodyCoupling, CouplingStep};
use demeter_ros::exchange::Exchange;
use demeter_ros::session::{Lockstep, Outcome};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn python() -> PathBuf {
    let p = std::env::var_os("DEMETER_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("../target/pyvenv/bin/python"));
    assert!(
        p.exists(),
        "no Python with the test peers' packages at {} (run scripts/test-all.sh, which creates \
         target/pyvenv with cyclonedds, iceoryx2 and mcap-ros2-support, or set DEMETER_PYTHON)",
        p.display()
    );
    p
}

fn out_dir(test: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("ros-topics")
        .join(test);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("test output folder");
    d
}

/// `unshare` flags for a private network namespace: `-rn` (a user namespace too, so that
/// the tests run without root where unprivileged user namespaces are allowed), else `-n`
/// (root).
fn netns_flags() -> &'static [&'static str] {
    static FLAGS: std::sync::OnceLock<&'static [&'static str]> = std::sync::OnceLock::new();
    FLAGS.get_or_init(|| {
        let ok = |f: &[&str]| {
            Command::new("unshare")
                .args(f)
                .arg("true")
                .status()
                .is_ok_and(|s| s.success())
        };
        if ok(&["-rn"]) { &["-rn"] } else { &["-n"] }
    })
}

/// Where a test script runs.
enum Net<'a> {
    /// a fresh network namespace with only `lo` up, DDS on this domain (the DDS tests never
    /// run outside one)
    Private(u16),
    /// the host, with this iceoryx2 prefix (no DDS in the script)
    Host(&'a str),
}

/// Runs `script` (bash, from the peers' folder) with `NODE`, `PY`, `PEERS`, `SCENES` and
/// `OUT` set, plus `ROS_DOMAIN_ID` and `CYCLONEDDS_URI` in a private namespace or `PREFIX`
/// on the host; returns its output. Panics when the namespace cannot be made or the script
/// fails.
fn run_script(net: Net, out: &Path, script: &str) -> String {
    let peers = root().join("tests/peers");
    let mut cmd = match net {
        Net::Private(domain) => {
            let full = format!(
                "set -e\nip link set lo up\n\
                 if ip -o addr | grep -v ' lo ' | grep -q inet; then echo 'namespace has more than lo' >&2; exit 99; fi\n\
                 cd \"$PEERS\"\n{script}"
            );
            let mut c = Command::new("unshare");
            c.args(netns_flags())
                .args(["bash", "-c", &full])
                .env("ROS_DOMAIN_ID", domain.to_string())
                .env(
                    "CYCLONEDDS_URI",
                    format!("file://{}", peers.join("cyclonedds.xml").display()),
                );
            c
        }
        Net::Host(prefix) => {
            let mut c = Command::new("bash");
            c.args(["-c", &format!("set -e\ncd \"$PEERS\"\n{script}")])
                .env("PREFIX", prefix);
            c
        }
    };
    let o = cmd
        .env("NODE", env!("CARGO_BIN_EXE_demeter-ros"))
        .env("PY", python())
        .env("PEERS", &peers)
        .env("SCENES", root().join("tests/scenes"))
        .env("OUT", out)
        .output()
        .expect("bash and util-linux's unshare (the DDS tests need the right to make a network namespace)");
    let text = format!(
        "--- stdout\n{}\n--- stderr\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        o.status.success(),
        "test script failed ({}):\n{text}",
        o.status
    );
    text
}

/// The `RESULT {json}` line a peer wrote to `file`.
fn result(file: &Path) -> Value {
    let text = std::fs::read_to_string(file).unwrap_or_default();
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("RESULT "))
        .unwrap_or_else(|| panic!("no RESULT line in {}:\n{text}", file.display()));
    let v: Value = serde_json::from_str(line).expect("peer result is JSON");
    assert!(v.get("error").is_none(), "peer reported an error: {v}");
    v
}

/// The node's summary line (`windows N sim_time T wall W digest D …`).
#[derive(Debug)]
struct NodeSummary {
    windows: u64,
    sim_time: f64,
    wall: f64,
    digest: String,
}

/// Every node summary in a script's output, in order.
fn node_summaries(text: &str) -> Vec<NodeSummary> {
    text.lines()
        .filter(|l| l.starts_with("windows "))
        .map(|line| {
            let w: Vec<&str> = line.split_whitespace().collect();
            let after = |key: &str| {
                w.iter()
                    .position(|x| *x == key)
                    .and_then(|i| w.get(i + 1))
                    .copied()
                    .unwrap_or_else(|| panic!("no {key} in the node summary: {line}"))
            };
            NodeSummary {
                windows: after("windows").parse().expect("window count"),
                sim_time: after("sim_time").parse().expect("simulation time"),
                wall: after("wall").parse().expect("wall time"),
                digest: after("digest").to_string(),
            }
        })
        .collect()
}

/// The one node summary of a script's output.
fn node_summary(text: &str) -> NodeSummary {
    let mut all = node_summaries(text);
    assert_eq!(all.len(), 1, "one node summary expected in:\n{text}");
    all.remove(0)
}

fn f(v: &Value) -> f64 {
    f64::from_bits(v.as_u64().expect("float bits"))
}

fn v3(v: &Value) -> [f64; 3] {
    [f(&v[0]), f(&v[1]), f(&v[2])]
}

fn scene(name: &str) -> Scene {
    Scene::load(&root().join("tests/scenes").join(name)).expect("scene")
}

/// The plate command a peer reported sending (`window`, `seq`, `pose`, `vel` as float bits).
fn plate_request(s: &Value) -> CouplingStep {
    let p = v3(&s["pose"]);
    let v = v3(&s["vel"]);
    CouplingStep {
        seq: s["seq"].as_u64().unwrap_or(0),
        window: s["window"].as_u64().unwrap_or(0),
        bodies: vec![BodyCoupling {
            body: "plate".into(),
            pose: Pose {
                position: Point {
                    x: p[0],
                    y: p[1],
                    z: p[2],
                },
                ..Pose::default()
            },
            twist: Twist {
                linear: Vector3 {
                    x: v[0],
                    y: v[1],
                    z: v[2],
                },
                ..Twist::default()
            },
            ..BodyCoupling::default()
        }],
        ..CouplingStep::default()
    }
}

/// Replays the commands a lockstep peer sent through an in-process session and checks that
/// every reply is bit-identical to the one the peer received; returns the final digest.
fn replay(sent: &[Value], replies: &[Value], session: &mut Lockstep) -> String {
    assert_eq!(sent.len(), replies.len());
    for (s, r) in sent.iter().zip(replies) {
        let req = plate_request(s);
        let Outcome::Stepped(mine) = session.handle(&req) else {
            panic!("in-process session did not step window {}", req.window);
        };
        let b = &mine.bodies[0];
        let w = &b.wrench;
        assert_eq!(mine.window, r["window"].as_u64().unwrap_or(u64::MAX));
        assert_eq!(
            [w.force.x, w.force.y, w.force.z],
            v3(&r["force"]),
            "force of window {}",
            mine.window
        );
        assert_eq!([w.torque.x, w.torque.y, w.torque.z], v3(&r["torque"]));
        assert_eq!(
            [b.pose.position.x, b.pose.position.y, b.pose.position.z],
            v3(&r["pose"])
        );
        assert_eq!(
            b.contacts as u64,
            r["contacts"].as_u64().unwrap_or(u64::MAX)
        );
    }
    format!("{:016x}", session.exchange.digest())
}

fn windows_in_order(replies: &[Value], start: u64) {
    for (k, r) in replies.iter().enumerate() {
        assert_eq!(
            r["window"].as_u64(),
            Some(start + k as u64),
            "reply {k} is for another window"
        );
    }
}

#[test]
fn contact_arrays_sum_to_the_published_wrench_and_to_the_engine_forces() {
    let out = out_dir("contacts");
    let text = run_script(
        Net::Private(31),
        &out,
        "\"$PY\" contacts_peer.py --windows 100 > \"$OUT/peer.out\" &\nP=$!\n\
         \"$NODE\" \"$SCENES/plate_bed.toml\" --windows 100 --wait-subscribers 1\nwait $P",
    );
    let r = result(&out.join("peer.out"));
    let rows = r["rows"].as_array().expect("rows");
    assert_eq!(
        rows.len(),
        100,
        "every window's array and wrench arrived: {r}\n{text}"
    );
    // the engine's own per-window body force, from an in-process run of the same scene
    let mut ex = Exchange::new(&scene("plate_bed.toml")).expect("exchange");
    let mut worst = 0.0f64;
    let mut touching = 0;
    for row in rows {
        let w = row["window"].as_u64().expect("window");
        while ex.window < w {
            ex.step_window().expect("step");
        }
        let n = row["contacts"].as_u64().expect("count");
        let arr = ex.contact_array(0);
        assert_eq!(n, arr.contacts.len() as u64, "contact count of window {w}");
        // the peer summed the array in its order, as the node sums: bit-identical
        assert_eq!(
            row["sum"], row["wrench"],
            "window {w}: contact sum vs WrenchStamped"
        );
        let engine = ex.engine_body_forces()[0];
        let sum = v3(&row["sum"]);
        for k in 0..3 {
            let scale = engine[2].abs().max(1e-12);
            worst = worst.max((sum[k] - engine[k]).abs() / scale);
        }
        touching += (n > 0 && sum[2] != 0.0) as usize;
    }
    println!(
        "contacts: 100 windows, {touching} with load; contact sum = WrenchStamped bit for bit; \
         worst |sum − engine wall force| / |F_z| = {worst:.2e}"
    );
    assert!(
        touching >= 90,
        "the bed loads the plate in most windows ({touching})"
    );
    // the engine sums the same forces wall by wall: equal to round-off
    assert!(worst <= 1e-12, "contact sum vs engine force: {worst:e}");
}

#[test]
fn lockstep_over_dds_steps_100_windows_once_each_and_matches_an_in_process_run() {
    let out = out_dir("lockstep");
    let text = run_script(
        Net::Private(32),
        &out,
        "\"$NODE\" \"$SCENES/plate_bed.toml\" --mode lockstep --windows 100 --idle-timeout 60 &\nN=$!\n\
         \"$PY\" lockstep_peer.py --windows 100 > \"$OUT/peer.out\"\nwait $N",
    );
    let r = result(&out.join("peer.out"));
    let replies = r["replies"].as_array().expect("replies");
    assert_eq!(replies.len(), 100);
    windows_in_order(replies, 0);
    assert_eq!(r["missed"], 0);
    let NodeSummary {
        windows, digest, ..
    } = node_summary(&text);
    assert_eq!(windows, 100, "the node stepped exactly 100 windows");
    let mut session = Lockstep::new(Exchange::new(&scene("plate_bed.toml")).expect("exchange"));
    let mine = replay(r["sent"].as_array().expect("sent"), replies, &mut session);
    assert_eq!(mine, digest, "final state: node vs in-process run");
    println!(
        "lockstep DDS: 100 windows, resent {} · round trip p50 {:.0} µs, p99 {:.0} µs · final digest {digest} = in-process",
        r["resent"],
        r["latency_p50_us"].as_f64().unwrap_or(f64::NAN),
        r["latency_p99_us"].as_f64().unwrap_or(f64::NAN)
    );
}

#[test]
fn a_dead_peer_and_malformed_commands_leave_the_node_running_and_the_state_unchanged() {
    let out = out_dir("robust");
    let text = run_script(
        Net::Private(33),
        &out,
        "\"$NODE\" \"$SCENES/plate_bed.toml\" --mode lockstep --windows 50 --idle-timeout 60 &\nN=$!\n\
         \"$PY\" lockstep_peer.py --windows 50 --die-after 20 > \"$OUT/a.out\" || echo \"peer A exit $?\"\n\
         \"$PY\" lockstep_peer.py --windows 30 --continue-run --bad > \"$OUT/b.out\"\nwait $N",
    );
    assert!(
        text.contains("peer A exit 137"),
        "peer A was killed:\n{text}"
    );
    let b = result(&out.join("b.out"));
    assert_eq!(
        b["start"], 20,
        "the second peer continued at the node's window"
    );
    let rej = b["rejections"].as_array().expect("rejections");
    let expect = [
        ("nan pose", "not finite"),
        ("unknown body", "unknown body \"no_such_body\""),
        ("not a unit quaternion", "not a unit quaternion"),
        ("wrong window", "request for window 27, expected 20"),
    ];
    assert_eq!(rej.len(), expect.len(), "{rej:?}");
    for (k, ((what, msg), got)) in expect.iter().zip(rej).enumerate() {
        assert_eq!(got["what"], *what);
        assert_eq!(got["status"], 1, "{what}: the reply says REJECTED");
        let m = got["message"].as_str().unwrap_or("");
        assert!(m.contains(msg), "{what}: the reply said \"{m}\"");
        assert_eq!(
            got["rejected"],
            k as u64 + 1,
            "{what}: rejection counted in the status"
        );
        assert_eq!(got["level"], 2, "{what}: an ERROR status");
        assert_eq!(got["window"], 20, "{what}: the node did not step");
    }
    let replies_b = b["replies"].as_array().expect("replies");
    windows_in_order(replies_b, 20);
    let NodeSummary {
        windows, digest, ..
    } = node_summary(&text);
    assert_eq!(windows, 50);
    // peer A died after its 20th reply; it printed each accepted command as it went
    let mut session = Lockstep::new(Exchange::new(&scene("plate_bed.toml")).expect("exchange"));
    let a_text = std::fs::read_to_string(out.join("a.out")).unwrap_or_default();
    assert!(!a_text.contains("RESULT"), "peer A died before reporting");
    let first: Vec<Value> = a_text
        .lines()
        .filter_map(|l| l.strip_prefix("SENT "))
        .map(|l| serde_json::from_str(l).expect("SENT line"))
        .collect();
    assert_eq!(first.len(), 20, "peer A's accepted windows");
    for s in &first {
        assert!(matches!(
            session.handle(&plate_request(s)),
            Outcome::Stepped(_)
        ));
    }
    let mine = replay(b["sent"].as_array().expect("sent"), replies_b, &mut session);
    assert_eq!(
        mine, digest,
        "final state: node vs in-process run of the accepted commands"
    );
    println!(
        "robustness: peer killed after 20 windows, node kept serving; 4 malformed requests rejected with status; final digest {digest} = in-process"
    );
}

fn shm_cleanup(prefix: &str) {
    let rm_matching = |dir: &Path| {
        let mut stack = vec![dir.to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
                let p = e.path();
                if p.is_dir() {
                    stack.push(p);
                } else if e.file_name().to_string_lossy().starts_with(prefix) {
                    let _ = std::fs::remove_file(&p);
                }
            }
        }
    };
    rm_matching(Path::new("/dev/shm"));
    rm_matching(&std::env::temp_dir().join("iceoryx2"));
}

fn shm_files(prefix: &str) -> usize {
    std::fs::read_dir("/dev/shm")
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(prefix))
        .count()
}

#[test]
fn lockstep_over_iceoryx2_matches_the_in_process_run_and_rejects_bad_requests() {
    let out = out_dir("shm");
    let prefix = format!("dmt{}_", std::process::id());
    shm_cleanup(&prefix);
    let text = run_script(
        Net::Host(&prefix),
        &out,
        "\"$NODE\" \"$SCENES/plate_bed.toml\" --transport shm --shm-prefix \"$PREFIX\" --mode lockstep --windows 100 --idle-timeout 60 &\nN=$!\n\
         \"$PY\" shm_peer.py --windows 100 --prefix \"$PREFIX\" --bad > \"$OUT/peer.out\"\nwait $N",
    );
    let r = result(&out.join("peer.out"));
    println!("iceoryx2 files left by the run: {}", shm_files(&prefix));
    shm_cleanup(&prefix);
    assert_eq!(
        shm_files(&prefix),
        0,
        "the test removed its shared-memory files"
    );
    let rej = r["rejections"].as_array().expect("rejections");
    assert_eq!(rej.len(), 3, "{rej:?}");
    for (got, (what, msg)) in rej.iter().zip([
        ("nan pose", "not finite"),
        ("unknown body", "unknown body"),
        ("wrong window", "request for window 5, expected 0"),
    ]) {
        assert_eq!(got["what"], what);
        assert_eq!(got["status"], 1, "{what}: REJECTED");
        assert!(
            got["message"].as_str().unwrap_or("").contains(msg),
            "{what}: {got}"
        );
    }
    let replies = r["replies"].as_array().expect("replies");
    assert_eq!(replies.len(), 100);
    windows_in_order(replies, 0);
    assert_eq!(r["missed"], 0);
    let NodeSummary {
        windows, digest, ..
    } = node_summary(&text);
    assert_eq!(windows, 100);
    let mut session = Lockstep::new(Exchange::new(&scene("plate_bed.toml")).expect("exchange"));
    let mine = replay(r["sent"].as_array().expect("sent"), replies, &mut session);
    assert_eq!(mine, digest, "final state: node vs in-process run");
    println!(
        "lockstep iceoryx2: 100 windows · round trip p50 {:.0} µs, p99 {:.0} µs · final digest {digest} = in-process",
        r["latency_p50_us"].as_f64().unwrap_or(f64::NAN),
        r["latency_p99_us"].as_f64().unwrap_or(f64::NAN)
    );
}

#[test]
fn a_recording_reads_back_with_an_independent_reader_equal_to_what_was_published() {
    let out = out_dir("record");
    run_script(
        Net::Private(34),
        &out,
        "\"$PY\" record_peer.py --mcap \"$OUT/run.mcap\" --windows 60 > \"$OUT/peer.out\" &\nP=$!\n\
         \"$NODE\" \"$SCENES/plate_bed.toml\" --windows 60 --status-every 5 --wait-subscribers 1 --record \"$OUT/run.mcap\"\nwait $P",
    );
    let r = result(&out.join("peer.out"));
    for t in [
        "/demeter/contact_forces",
        "/demeter/bodies/plate/wrench",
        "/demeter/step_reply",
        "/demeter/status",
        "/clock",
    ] {
        let x = &r["topics"][t];
        assert_eq!(x["mismatched"], 0, "{t}: {x}");
        assert_eq!(x["received_not_recorded"], 0, "{t}: {x}");
        assert!(x["compared"].as_u64().unwrap_or(0) > 0, "{t}: {x}");
    }
    for t in ["/demeter/contact_forces", "/demeter/step_reply"] {
        assert_eq!(r["topics"][t]["recorded"], 60, "{t}: one per window");
        assert_eq!(
            r["topics"][t]["compared"], 60,
            "{t}: every message compared"
        );
    }
    // the second reader (rosbags) decodes the same messages
    for (t, x) in r["rosbags"].as_object().expect("rosbags report") {
        assert_eq!(x["mismatched"], 0, "rosbags, {t}: {x}");
        assert_eq!(
            x["compared"], r["topics"][t]["compared"],
            "rosbags, {t}: {x}"
        );
    }
    assert_eq!(r["rosbags"].as_object().map(|o| o.len()), Some(4));
    assert_eq!(r["sample_contacts"], 36, "the comparison saw the contacts");
    // particles every 10 windows: 16 bytes (x y z radius, float32) per particle
    assert_eq!(r["clouds"], 6);
    assert_eq!(r["cloud_width"], 108);
    assert_eq!(r["cloud_bytes"], 108 * 16);
    assert_eq!(
        r["cloud_fields"],
        serde_json::json!(["x", "y", "z", "radius"])
    );
    assert!(r["sample_force_z"].as_f64().is_some_and(|z| z < 0.0));
    let schemas: Vec<&str> = r["schemas"]
        .as_array()
        .expect("schemas")
        .iter()
        .filter_map(|s| s.as_str())
        .collect();
    assert!(schemas.contains(&"demeter_msgs/msg/ContactForceArray"));
    println!("record: {}", r["topics"]);
}

#[test]
fn a_burst_of_1000_large_contact_arrays_arrives_whole_and_a_lossy_reader_sees_its_loss() {
    let out = out_dir("burst");
    let text = run_script(
        Net::Private(35),
        &out,
        "for run in 0 32 lossy; do\n\
         if [ $run = lossy ]; then rate=0; flag=--lossy; else rate=$run; flag=; fi\n\
         \"$PY\" burst_peer.py --expected 1000 $flag > \"$OUT/peer_$run.out\" &\nP=$!\n\
         \"$NODE\" \"$SCENES/bed.toml\" --windows 1000 --cloud-every 0 --wait-subscribers 1 --contact-rate $rate --linger 1\n\
         wait $P\ndone",
    );
    let walls: Vec<f64> = node_summaries(&text).iter().map(|n| n.wall).collect();
    assert_eq!(walls.len(), 3, "three node runs");
    for (k, run) in ["0", "32", "lossy"].iter().enumerate() {
        let r = result(&out.join(format!("peer_{run}.out")));
        assert_eq!(r["published"], 1000);
        assert_eq!(r["contacts_per_array"], 1024);
        let (rx, lost) = (
            r["received"].as_u64().unwrap_or(0),
            r["lost"].as_u64().unwrap_or(u64::MAX),
        );
        // every array is either received or found lost by its sequence number
        assert_eq!(rx + lost, 1000, "{r}");
        let found = ["lost_at_start", "lost_in_gaps", "lost_at_end"]
            .iter()
            .map(|k| r[*k].as_u64().unwrap_or(0))
            .sum::<u64>();
        if *run == "lossy" {
            assert!(lost > 0, "the lossy reader must lose arrays: {r}");
            assert_eq!(found, lost, "loss found by sequence numbers: {r}");
        } else {
            // reliable writer with flow control: nothing is lost, paced or not
            assert_eq!(lost, 0, "contact rate {run} MB/s: {r}");
        }
        println!(
            "burst {run} (contact rate MB/s; lossy = best-effort reader keeping 1): 1000 arrays of \
             1024 contacts (73.8 kB) published at {:.0}/s; received {rx}, lost {lost}, found by \
             sequence number {found}; Python peer decoded {:.0}/s",
            1000.0 / walls[k],
            r["receive_rate_hz"].as_f64().unwrap_or(f64::NAN)
        );
    }
}

#[test]
fn free_mode_follows_an_external_clock_and_takes_standard_pose_commands() {
    let out = out_dir("free");
    let text = run_script(
        Net::Private(36),
        &out,
        "\"$NODE\" \"$SCENES/plate_bed.toml\" --external-clock --windows 20 --status-every 1 --max-age 0.001 &\nN=$!\n\
         \"$PY\" free_peer.py > \"$OUT/peer.out\"\nwait $N",
    );
    let r = result(&out.join("peer.out"));
    assert_eq!(r["held_at_start"], 0, "no step before the clock moves");
    assert_eq!(
        r["held_at_10"], 10,
        "the clock at 10 windows holds the node there"
    );
    assert_eq!(r["final_window"], 20);
    let z = |w: u64| r["z"][w.to_string()].as_f64().unwrap_or(f64::NAN);
    for w in 0..10 {
        assert_eq!(
            z(w),
            -0.005,
            "window {w}: the plate rests where the scene put it"
        );
    }
    for w in 10..20 {
        assert_eq!(z(w), -0.00499, "window {w}: the commanded pose");
    }
    assert_eq!(r["stale"], 1, "the old command was ignored as stale");
    // pose and twist apply together when they arrive within one window, else one by one
    let n = r["received"].as_u64().unwrap_or(0);
    assert!((1..=2).contains(&n), "commands applied: {n}");
    assert_eq!(node_summary(&text).windows, 20);
}

#[test]
fn free_mode_over_iceoryx2_paced_to_real_time_publishes_results_and_takes_commands() {
    let out = out_dir("shm_free");
    let prefix = format!("dmf{}_", std::process::id());
    shm_cleanup(&prefix);
    let text = run_script(
        Net::Host(&prefix),
        &out,
        "\"$PY\" shm_free_peer.py --prefix \"$PREFIX\" --windows 2000 > \"$OUT/peer.out\" &\nP=$!\n\
         sleep 1\n\
         \"$NODE\" \"$SCENES/plate_bed.toml\" --transport shm --shm-prefix \"$PREFIX\" --windows 2000 --duration 1 --realtime\nwait $P",
    );
    let r = result(&out.join("peer.out"));
    shm_cleanup(&prefix);
    assert_eq!(
        shm_files(&prefix),
        0,
        "the test removed its shared-memory files"
    );
    let n = node_summary(&text);
    let (sim, wall) = (n.sim_time, n.wall);
    assert_eq!(n.windows, 2000);
    assert!(
        wall >= sim,
        "--realtime keeps simulation time behind the wall clock: {n:?}"
    );
    assert!(r["received"].as_u64().unwrap_or(0) > 100, "{r}");
    assert_eq!(r["z_before"], -0.005);
    assert_eq!(
        r["z_after"],
        serde_json::json!([-0.00499]),
        "the command moved the plate"
    );
    println!(
        "free over iceoryx2: {sim} s simulated in {wall} s; peer received {} results, {} missing (found by sequence number)",
        r["received"], r["missing"]
    );
}
