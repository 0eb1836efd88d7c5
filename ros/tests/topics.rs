//! Topic-level tests of the node against real peers: Python Cyclone DDS (PyPI `cyclonedds`),
//! the official ROS 2 Python client (rclpy over rmw_fastrtps_cpp, from the PyPI `ros-*` wheels,
//! with `demeter_msgs` built from `msgs/` by `scripts/ros2-env.sh`) and Python iceoryx2 (PyPI
//! `iceoryx2`), plus an independent MCAP reader (`mcap-ros2-support`). The peers are in
//! `tests/peers/` (`rclpy_*.py`: the rclpy ones).
//!
//! **Network rule.** Every DDS test runs the node and its peers inside a private network
//! namespace with only loopback up (`unshare -rn`, or `unshare -n` as root where user
//! namespaces are off), both sides bound to loopback, each test on its own domain id; a
//! machine where neither is allowed fails these tests rather than run DDS on a real network.
//! iceoryx2 tests use their own prefix and remove their shared-memory files afterwards.

use demeter::scene::Scene;
use demeter_msgs::std_types::builtin_interfaces::Time;
use demeter_msgs::std_types::geometry_msgs::{
    Point, Pose, PoseStamped, Twist, TwistStamped, Vector3, WrenchStamped,
};
use demeter_msgs::std_types::rosgraph_msgs::Clock;
use demeter_msgs::std_types::sensor_msgs::PointCloud2;
use demeter_msgs::std_types::simulation_interfaces::{
    SetSimulationStateRequest, SimResult, SimulationState,
};
use demeter_msgs::std_types::tf2_msgs::TFMessage;
use demeter_msgs::{
    BeltSpeed, BodyCoupling, ContactForceArray, CouplingStep, RosMessage, SimStatus, topics,
};
use demeter_ros::control::Control;
use demeter_ros::exchange::Exchange;
use demeter_ros::record::cdr_bytes;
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

/// The Python of `target/ros2venv` (rclpy, rmw_fastrtps_cpp and the built demeter_msgs), or
/// `DEMETER_ROS2_PYTHON`.
fn ros2_python() -> PathBuf {
    std::env::var_os("DEMETER_ROS2_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("../target/ros2venv/bin/python"))
}

fn require_ros2_python() {
    let p = ros2_python();
    assert!(
        p.exists(),
        "no rclpy environment at {} (run scripts/ros2-env.sh, which installs the pinned ros-* \
         wheels into target/ros2venv and builds demeter_msgs into it, or set DEMETER_ROS2_PYTHON)",
        p.display()
    );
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

/// Runs `script` (bash, from the peers' folder) with `NODE`, `PY`, `RPY` (the rclpy Python),
/// `PEERS`, `SCENES` and `OUT` set, plus `ROS_DOMAIN_ID`, `CYCLONEDDS_URI` and the rclpy
/// settings (Fast DDS over UDP, discovery confined to this host) in a private namespace or
/// `PREFIX` on the host; returns its output. Panics when the namespace cannot be made or the script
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
                )
                .env("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
                .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
                // UDP on loopback only: no Fast DDS shared-memory files left behind
                .env("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4");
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
        .env("PY", if script.contains("$PY") { python() } else { PathBuf::new() })
        .env("RPY", {
            if script.contains("$RPY") {
                require_ros2_python();
            }
            ros2_python()
        })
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
    let (touching, worst) = check_contacts_against_the_engine(&r, 100, &text);
    println!(
        "contacts: 100 windows, {touching} with load; contact sum = WrenchStamped bit for bit; \
         worst |sum − engine wall force| / |F_z| = {worst:.2e}"
    );
}

/// Checks a peer's per-window rows (`contacts`, `sum` of the plate's contact forces in array
/// order, `wrench`) against each other and against an in-process run of the plate scene:
/// `windows` rows, counts equal to the engine's, sums equal to the `WrenchStamped` bit for bit
/// and to the engine's wall force to round-off, load in most windows. Returns the loaded
/// windows and the worst relative difference to the engine.
fn check_contacts_against_the_engine(r: &Value, windows: usize, text: &str) -> (usize, f64) {
    let rows = r["rows"].as_array().expect("rows");
    assert_eq!(
        rows.len(),
        windows,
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
    assert!(
        touching >= windows * 9 / 10,
        "the bed loads the plate in most windows ({touching})"
    );
    // the engine sums the same forces wall by wall: equal to round-off
    assert!(worst <= 1e-12, "contact sum vs engine force: {worst:e}");
    (touching, worst)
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
    // the heights the peer saw after sending the command: in free real-time mode the first
    // result may still be from the window before the command took effect, but the last one is
    // the commanded height, and nothing else appears
    let after: Vec<f64> = r["z_after"]
        .as_array()
        .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
        .unwrap_or_default();
    assert_eq!(
        after.last(),
        Some(&-0.00499),
        "the command moved the plate: {r}"
    );
    assert!(
        after.iter().all(|&z| z == -0.005 || z == -0.00499),
        "only the old and the commanded height: {r}"
    );
    println!(
        "free over iceoryx2: {sim} s simulated in {wall} s; peer received {} results, {} missing (found by sequence number)",
        r["received"], r["missing"]
    );
}

/// The ROS type name (`pkg/msg/Name`) the graph shows for a message type.
fn ros_type<M: RosMessage>() -> String {
    format!("{}/msg/{}", M::PACKAGE, M::NAME)
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn stamp_json(t: &Time) -> Value {
    serde_json::json!([t.sec, t.nanosec])
}

#[test]
fn an_rclpy_peer_finds_demeter_in_the_graph_and_decodes_its_topics_equal_to_the_engine() {
    require_ros2_python();
    let out = out_dir("rclpy_topics");
    let text = run_script(
        Net::Private(41),
        &out,
        "\"$RPY\" rclpy_topics_peer.py --windows 100 > \"$OUT/peer.out\" &\nP=$!\n\
         \"$NODE\" \"$SCENES/plate_bed.toml\" --windows 100 --wait-subscribers 1\nwait $P",
    );
    let r = result(&out.join("peer.out"));
    // the graph: node /demeter, the documented topics with their ROS type names
    let g = &r["graph"];
    let publishes = [
        (
            topics::CONTACT_FORCES.to_string(),
            ros_type::<ContactForceArray>(),
        ),
        (topics::STEP_REPLY.to_string(), ros_type::<CouplingStep>()),
        (topics::STATUS.to_string(), ros_type::<SimStatus>()),
        (topics::PARTICLES.to_string(), ros_type::<PointCloud2>()),
        (topics::CLOCK.to_string(), ros_type::<Clock>()),
        (topics::wrench("plate"), ros_type::<WrenchStamped>()),
        (topics::TF.to_string(), ros_type::<TFMessage>()),
    ];
    let subscribes = [
        (topics::STEP_REQUEST.to_string(), ros_type::<CouplingStep>()),
        (topics::cmd_pose("plate"), ros_type::<PoseStamped>()),
        (topics::cmd_twist("plate"), ros_type::<TwistStamped>()),
    ];
    // besides the node's own topics, ros2-client's node announces ROS's parameter events
    let infrastructure = ["/parameter_events", "/rosout"];
    for (side, list) in [
        ("publishers", &publishes[..]),
        ("subscribers", &subscribes[..]),
    ] {
        let got = g[side].as_object().expect("graph of /demeter");
        let own = got
            .keys()
            .filter(|t| !infrastructure.contains(&t.as_str()))
            .count();
        assert_eq!(own, list.len(), "{side} of /demeter: {got:?}");
        for (t, ty) in list {
            assert_eq!(got[t], serde_json::json!([ty]), "{side}: {t} in {g}");
        }
    }
    // decoded with the generated classes of the same packages
    for (t, ty) in [
        (topics::CONTACT_FORCES, ros_type::<ContactForceArray>()),
        (topics::STATUS, ros_type::<SimStatus>()),
        (topics::PARTICLES, ros_type::<PointCloud2>()),
        (topics::CLOCK, ros_type::<Clock>()),
        ("wrench", ros_type::<WrenchStamped>()),
    ] {
        assert_eq!(r["types"][t], ty, "class of the messages received on {t}");
    }
    let (touching, worst) = check_contacts_against_the_engine(&r, 100, &text);
    for row in r["rows"].as_array().expect("rows") {
        assert_eq!(row["frame_id"], "world");
        assert_eq!(row["wrench_frame_id"], "world");
    }
    // status, clock and particles against an in-process run: window by window
    let mut ex = Exchange::new(&scene("plate_bed.toml")).expect("exchange");
    let mut stamps = vec![stamp_json(&ex.status(0, SimStatus::FREE).header.stamp)];
    let mut clouds = vec![(stamps[0].clone(), hex(&ex.cloud().data))];
    while ex.window < 100 {
        ex.step_window().expect("step");
        stamps.push(stamp_json(&ex.status(0, SimStatus::FREE).header.stamp));
        clouds.push((stamps[stamps.len() - 1].clone(), hex(&ex.cloud().data)));
    }
    let st = &r["status"];
    let mine = ex.status(0, SimStatus::FREE);
    assert_eq!(st["window"], 100, "the last status is of the last window");
    assert_eq!(st["mode"], SimStatus::FREE);
    assert_eq!(st["particles"], mine.particles);
    assert_eq!(st["contacts"], mine.contacts);
    assert_eq!(st["kinetic_energy"], mine.kinetic_energy.to_bits());
    assert_eq!(st["stamp"], stamp_json(&mine.header.stamp));
    let clock = r["clock"].as_array().expect("clock");
    assert!(!clock.is_empty(), "/clock received");
    let at = |s: &Value| stamps.iter().position(|x| x == s);
    let windows: Vec<usize> = clock
        .iter()
        .map(|c| at(c).unwrap_or_else(|| panic!("/clock {c} is no window's end")))
        .collect();
    assert!(
        windows.windows(2).all(|p| p[0] <= p[1]),
        "/clock never runs back: {windows:?}"
    );
    let c = &r["cloud"];
    assert_eq!(c["width"], 108);
    assert_eq!(c["height"], 1);
    assert_eq!(c["point_step"], 16);
    assert_eq!(
        c["fields"],
        serde_json::json!([
            ["x", 0, 7, 1],
            ["y", 4, 7, 1],
            ["z", 8, 7, 1],
            ["radius", 12, 7, 1]
        ])
    );
    let (_, data) = clouds
        .iter()
        .find(|(s, _)| *s == c["stamp"])
        .unwrap_or_else(|| panic!("cloud stamp {} is no window's end", c["stamp"]));
    assert_eq!(
        c["data"].as_str(),
        Some(data.as_str()),
        "cloud at {}: x y z radius as float32 equal to the engine's",
        c["stamp"]
    );
    println!(
        "rclpy topics: /demeter in the graph after {:.2} s with {} publishers and {} subscriptions \
         of the documented types; 100 windows, {touching} with load, contact sum = WrenchStamped \
         bit for bit, worst |sum − engine| / |F_z| = {worst:.2e}; last SimStatus = engine; \
         {} /clock stamps and {} clouds (first equal to the engine's particles)",
        r["discovered_after_s"].as_f64().unwrap_or(f64::NAN),
        publishes.len(),
        subscribes.len(),
        clock.len(),
        r["clouds"]
    );
}

#[test]
fn lockstep_from_an_rclpy_master_steps_2000_windows_once_each_bit_identical_to_an_in_process_run() {
    require_ros2_python();
    let out = out_dir("rclpy_lockstep");
    let text = run_script(
        Net::Private(42),
        &out,
        "\"$NODE\" \"$SCENES/plate_bed.toml\" --mode lockstep --windows 2000 --idle-timeout 60 &\nN=$!\n\
         \"$RPY\" rclpy_lockstep_peer.py --windows 2000 --bad > \"$OUT/peer.out\"\nwait $N",
    );
    let r = result(&out.join("peer.out"));
    assert_eq!(
        r["reply_type"], "demeter_msgs.msg._coupling_step.CouplingStep",
        "replies decoded with the generated class"
    );
    let rej = r["rejections"].as_array().expect("rejections");
    let expect = [
        ("nan pose", "not finite"),
        ("unknown body", "unknown body \"no_such_body\""),
        ("not a unit quaternion", "not a unit quaternion"),
        ("wrong window", "request for window 7, expected 0"),
    ];
    assert_eq!(rej.len(), expect.len(), "{rej:?}");
    for (k, ((what, msg), got)) in expect.iter().zip(rej).enumerate() {
        assert_eq!(got["what"], *what);
        assert_eq!(got["status"], CouplingStep::REJECTED, "{what}: REJECTED");
        let m = got["message"].as_str().unwrap_or("");
        assert!(m.contains(msg), "{what}: the reply said \"{m}\"");
        assert_eq!(got["rejected"], k as u64 + 1, "{what}: counted");
        assert_eq!(got["level"], SimStatus::ERROR, "{what}: an ERROR status");
        assert_eq!(got["window"], 0, "{what}: the node did not step");
    }
    let replies = r["replies"].as_array().expect("replies");
    assert_eq!(replies.len(), 2000);
    windows_in_order(replies, 0);
    assert_eq!(r["missed"], 0);
    let NodeSummary {
        windows, digest, ..
    } = node_summary(&text);
    assert_eq!(windows, 2000, "the node stepped exactly 2000 windows");
    let mut session = Lockstep::new(Exchange::new(&scene("plate_bed.toml")).expect("exchange"));
    let sent = r["sent"].as_array().expect("sent");
    let mine = replay(sent, replies, &mut session);
    assert_eq!(mine, digest, "final state: node vs in-process run");
    // /tf after every window: the plate's frame under the world frame, as the engine has it
    let tf = r["tf"].as_object().expect("tf by stamp");
    let mut session = Lockstep::new(Exchange::new(&scene("plate_bed.toml")).expect("exchange"));
    let mut moved = 0.0f64;
    for s in sent {
        assert!(matches!(
            session.handle(&plate_request(s)),
            Outcome::Stepped(_)
        ));
        let m = session.exchange.transforms();
        let [t] = &m.transforms[..] else {
            panic!("one transform per body: {m:?}");
        };
        let key = format!("{}.{:09}", t.header.stamp.sec, t.header.stamp.nanosec);
        let (p, q) = (t.transform.translation, t.transform.rotation);
        let want = serde_json::json!([[
            "world",
            "plate",
            p.x.to_bits(),
            p.y.to_bits(),
            p.z.to_bits(),
            q.x.to_bits(),
            q.y.to_bits(),
            q.z.to_bits(),
            q.w.to_bits()
        ]]);
        assert_eq!(tf.get(&key), Some(&want), "/tf at {key}");
        moved = moved.max((p.z + 0.005).abs());
    }
    assert!(
        moved > 4e-4,
        "the plate moved under the master's commands ({moved} m)"
    );
    println!(
        "lockstep rclpy (Fast DDS): 2000 windows, resent {} · round trip p50 {:.0} µs, p99 {:.0} µs · \
         4 malformed requests rejected · final digest {digest} = in-process · /tf of every window = engine",
        r["resent"],
        r["latency_p50_us"].as_f64().unwrap_or(f64::NAN),
        r["latency_p99_us"].as_f64().unwrap_or(f64::NAN)
    );
}

#[test]
fn the_generated_interface_classes_and_the_nodes_serde_mirrors_read_each_others_cdr() {
    require_ros2_python();
    let out = out_dir("rclpy_cdr");
    let mut ex = Exchange::new(&scene("plate_bed.toml")).expect("exchange");
    for _ in 0..20 {
        ex.step_window().expect("step");
    }
    let arr = ex.contact_array(7);
    assert!(!arr.contacts.is_empty(), "the bed touches the plate");
    let reply = ex.reply(3);
    let mut request = reply.clone();
    request.belts = vec![BeltSpeed {
        name: "belt_a".into(),
        speed: -0.25,
    }];
    let refusal = ex.refusal(20, CouplingStep::REJECTED, "unknown body \"x\"");
    let mut status = ex.status(5, SimStatus::LOCKSTEP);
    status.level = SimStatus::WARN;
    status.message = "2 inputs lost".into();
    let tf = ex.transforms();
    let cdr = |ty: String, bytes: Vec<u8>| serde_json::json!({"type": ty, "cdr": hex(&bytes)});
    let items = serde_json::json!([
        cdr(
            ros_type::<ContactForceArray>(),
            cdr_bytes(&arr).expect("cdr")
        ),
        cdr(ros_type::<CouplingStep>(), cdr_bytes(&reply).expect("cdr")),
        cdr(
            ros_type::<CouplingStep>(),
            cdr_bytes(&request).expect("cdr")
        ),
        cdr(
            ros_type::<CouplingStep>(),
            cdr_bytes(&refusal).expect("cdr")
        ),
        cdr(ros_type::<SimStatus>(), cdr_bytes(&status).expect("cdr")),
        cdr(ros_type::<TFMessage>(), cdr_bytes(&tf).expect("cdr")),
    ]);
    let input = out.join("messages.json");
    std::fs::write(&input, items.to_string()).expect("write messages");
    let o = Command::new(ros2_python())
        .arg(root().join("tests/peers/rclpy_cdr_peer.py"))
        .arg(&input)
        .current_dir(root().join("tests/peers"))
        .output()
        .expect("rclpy Python");
    std::fs::write(out.join("peer.out"), &o.stdout).expect("peer output");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = result(&out.join("peer.out"));
    let m = r["messages"].as_array().expect("messages");
    assert_eq!(m.len(), 6);
    for x in m {
        assert_eq!(x["len"], x["back_len"], "rclpy writes as many bytes: {x}");
        assert_eq!(x["round_trip_equal"], true, "{x}");
    }
    // what rclpy wrote, read by the node's mirrors: the messages the node started from
    let back = |k: usize| -> Vec<u8> {
        let h = m[k]["back"].as_str().expect("bytes written back");
        (0..h.len() / 2)
            .map(|i| u8::from_str_radix(&h[2 * i..2 * i + 2], 16).expect("hex"))
            .collect()
    };
    assert_eq!(from_cdr::<ContactForceArray>(&back(0)), arr);
    assert_eq!(from_cdr::<CouplingStep>(&back(1)), reply);
    assert_eq!(from_cdr::<CouplingStep>(&back(2)), request);
    assert_eq!(from_cdr::<CouplingStep>(&back(3)), refusal);
    assert_eq!(from_cdr::<SimStatus>(&back(4)), status);
    assert_eq!(from_cdr::<TFMessage>(&back(5)), tf);
    let c = arr.contacts.last().expect("contact");
    assert_eq!(m[0]["window"], 20);
    assert_eq!(m[0]["seq"], 7);
    assert_eq!(m[0]["bodies"], serde_json::json!(["plate"]));
    assert_eq!(m[0]["contacts"], arr.contacts.len());
    assert_eq!(
        m[0]["last"],
        serde_json::json!([
            c.particle_id,
            c.body,
            c.force.z.to_bits(),
            c.overlap.to_bits()
        ])
    );
    assert_eq!(m[1]["window"], 19);
    assert_eq!(m[1]["bodies"], serde_json::json!(["plate"]));
    assert_eq!(
        m[2]["belts"],
        serde_json::json!([["belt_a", (-0.25f64).to_bits()]])
    );
    let consts = [
        CouplingStep::OK,
        CouplingStep::REJECTED,
        CouplingStep::FAILED,
    ];
    assert_eq!(m[3]["constants"], serde_json::json!(consts));
    assert_eq!(m[3]["status"], CouplingStep::REJECTED);
    assert_eq!(m[3]["message"], "unknown body \"x\"");
    assert_eq!(m[4]["mode"], SimStatus::LOCKSTEP);
    assert_eq!(m[4]["level"], SimStatus::WARN);
    assert_eq!(m[4]["message"], "2 inputs lost");
    assert_eq!(m[4]["particles"], 108);
    assert_eq!(m[4]["kinetic_energy"], status.kinetic_energy.to_bits());
    let consts = [
        SimStatus::OK,
        SimStatus::WARN,
        SimStatus::ERROR,
        SimStatus::FREE,
        SimStatus::LOCKSTEP,
    ];
    assert_eq!(m[4]["constants"], serde_json::json!(consts));
    assert_eq!(m[5]["frames"], serde_json::json!([["world", "plate"]]));
    assert_eq!(
        m[5]["z"],
        serde_json::json!([tf.transforms[0].transform.translation.z.to_bits()])
    );
    println!(
        "generated classes: 6 messages ({} bytes) read by rclpy, written back and read by the \
         node's mirrors equal to the originals",
        m.iter()
            .map(|x| x["len"].as_u64().unwrap_or(0))
            .sum::<u64>()
    );
}

/// A message from CDR bytes as ROS 2 sends them (little-endian encapsulation header first).
fn from_cdr<M: serde::de::DeserializeOwned>(bytes: &[u8]) -> M {
    assert_eq!(
        bytes.get(..2),
        Some(&[0u8, 1][..]),
        "little-endian plain CDR"
    );
    cdr_encoding::from_bytes::<M, byteorder::LittleEndian>(&bytes[4..])
        .expect("CDR the node's mirrors read")
        .0
}

#[test]
fn simulation_interfaces_services_from_rclpy_step_pause_reset_and_refuse_bad_requests() {
    require_ros2_python();
    let out = out_dir("rclpy_services");
    let text = run_script(
        Net::Private(43),
        &out,
        // a paused node runs until told to quit: a failed peer must not leave it running
        "\"$NODE\" \"$SCENES/plate_bed.toml\" --paused --duration 1000 --windows 100000 &\nN=$!\n\
         \"$RPY\" rclpy_services_peer.py > \"$OUT/peer.out\" || { kill $N; wait $N; exit 1; }\nwait $N",
    );
    let r = result(&out.join("peer.out"));
    // the graph: the five services with their standard types (ros2-client's node also
    // serves ROS's parameter services)
    let services = r["services"].as_object().expect("services of /demeter");
    for (name, ty) in topics::SIM_SERVICES {
        assert_eq!(
            services.get(name),
            Some(&serde_json::json!([format!(
                "simulation_interfaces/srv/{ty}"
            )])),
            "{name} in {services:?}"
        );
    }
    let (ok, unsupported, incorrect, failed) = (
        SimResult::OK,
        SimResult::FEATURE_UNSUPPORTED,
        SimResult::INCORRECT_STATE,
        SimResult::OPERATION_FAILED,
    );
    let codes = [unsupported, ok, SimResult::NOT_FOUND, incorrect, failed];
    assert_eq!(r["result_codes"], serde_json::json!(codes));
    let log = r["log"].as_array().expect("calls");
    assert_eq!(
        log[0]["features"],
        serde_json::json!(Control::features().features)
    );
    let (paused, stopped) = (
        SimulationState::STATE_PAUSED,
        SimulationState::STATE_STOPPED,
    );
    // (call, result, state reported by get_state)
    let expect: [(&str, u8, Option<u8>); 30] = [
        ("get_state", ok, Some(paused)),
        ("step", ok, None),
        ("step", failed, None),
        (
            "set_state",
            SetSimulationStateRequest::ALREADY_IN_TARGET_STATE,
            None,
        ),
        (
            "set_state",
            SetSimulationStateRequest::INCORRECT_TRANSITION,
            None,
        ),
        ("reset", unsupported, None),
        ("get_state", ok, Some(paused)),
        ("set_state", ok, None),
        ("step", incorrect, None),
        ("set_state", ok, None),
        ("get_state", ok, Some(paused)),
        ("reset", ok, None),
        ("step", ok, None),
        ("set_state", ok, None),
        ("get_state", ok, Some(stopped)),
        ("step", incorrect, None),
        ("set_state", ok, None),
        ("step", ok, None),
        ("entities", ok, None),
        ("entities", unsupported, None),
        ("get_entity", ok, None),
        ("get_entity", SimResult::NOT_FOUND, None),
        ("set_entity", ok, None),
        ("set_entity", SimResult::NOT_FOUND, None),
        ("set_entity", failed, None),
        ("set_entity", failed, None),
        ("set_entity", failed, None),
        ("step", ok, None),
        ("get_entity", ok, None),
        ("set_state", ok, None),
    ];
    assert_eq!(log.len(), expect.len() + 1, "{log:?}");
    for (k, (call, (what, code, state))) in log[1..].iter().zip(&expect).enumerate() {
        assert_eq!(call["call"], *what, "call {k}: {call}");
        assert_eq!(call["result"], *code, "call {k}: {call}");
        if let Some(s) = state {
            assert_eq!(call["state"], *s, "call {k}: {call}");
        }
        let failed = *code != ok;
        assert_eq!(
            call["message"].as_str().is_some_and(|m| !m.is_empty()),
            failed,
            "call {k}: a refusal says why, a success says nothing: {call}"
        );
    }
    // paused: nothing steps on its own; playing ran on until paused
    assert_eq!(r["idle_while_paused"], 0, "no window while paused");
    assert!(
        r["played_to"].as_i64().unwrap_or(0) >= 20,
        "{}",
        r["played_to"]
    );
    // the five steps after the reset repeat the first five bit for bit, as an in-process run
    let mut ex = Exchange::new(&scene("plate_bed.toml")).expect("exchange");
    let mut mine = Vec::new();
    for _ in 0..5 {
        ex.step_window().expect("step");
        let b = &ex.reply(0).bodies[0];
        let f = b.wrench.force;
        mine.push(serde_json::json!({
            "window": ex.window - 1,
            "force": [f.x.to_bits(), f.y.to_bits(), f.z.to_bits()],
            "pose_z": b.pose.position.z.to_bits(),
            "contacts": b.contacts,
        }));
    }
    assert_eq!(r["first"], serde_json::json!(mine), "first five steps");
    assert_eq!(r["second"], r["first"], "after the reset");
    assert_eq!(r["third"], serde_json::json!(mine[..3]), "after the stop");
    // after the stop: 3 fresh windows, then the entity calls and one step
    let mut ex = Exchange::new(&scene("plate_bed.toml")).expect("exchange");
    for _ in 0..3 {
        ex.step_window().expect("step");
    }
    // entities: the plate; its state after the stop and 3 steps = the engine's
    assert_eq!(log[19]["entities"], serde_json::json!(["plate"]));
    let pose_bits = |b: &BodyCoupling| {
        let (p, q) = (b.pose.position, b.pose.orientation);
        serde_json::json!([p.x, p.y, p.z, q.x, q.y, q.z, q.w].map(f64::to_bits))
    };
    let plate = ex.bodies().remove(0);
    assert_eq!(
        log[21]["pose"],
        pose_bits(&plate),
        "GetEntityState = engine"
    );
    assert_eq!(log[21]["frame"], "world");
    for k in [22, 24, 25, 26, 27] {
        assert!(
            log[k]["message"].as_str().is_some_and(|m| !m.is_empty()),
            "{}",
            log[k]
        );
    }
    // the one good SetEntityState commanded the plate for the next window, as cmd_pose does
    let cmd = BodyCoupling {
        body: "plate".into(),
        pose: Pose {
            position: Point {
                x: 0.025,
                y: 0.025,
                z: -0.00499,
            },
            ..Pose::default()
        },
        ..BodyCoupling::default()
    };
    ex.command_body(&cmd).expect("command");
    ex.step_window().expect("step");
    let plate = ex.bodies().remove(0);
    assert_eq!(plate.pose.position.z, -0.00499);
    assert_eq!(
        log[29]["pose"],
        pose_bits(&plate),
        "state after the set and a step"
    );
    assert_eq!(
        r["fourth"][0]["pose_z"],
        (-0.00499f64).to_bits(),
        "reply of the window after the set"
    );
    let n = node_summary(&text);
    assert_eq!(n.windows, 4);
    assert_eq!(n.digest, format!("{:016x}", ex.digest()), "final state");
    assert!(
        text.contains("rejected 12"),
        "the 12 refusals counted: {text}"
    );
    // the node's options as read-only ROS parameters
    let p = &r["parameters"];
    for name in [
        "scene",
        "mode",
        "frame_id",
        "window_seconds",
        "substeps",
        "bodies",
    ] {
        assert!(
            p["listed"]
                .as_array()
                .is_some_and(|l| l.iter().any(|x| x == name)),
            "{name} listed: {p}"
        );
    }
    assert_eq!(
        p["values"],
        serde_json::json!({
            "mode": "free",
            "frame_id": "world",
            "window_seconds": ex.window_seconds().to_bits(),
            "cloud_every": 10,
            "paused": true,
            "bodies": ["plate"],
        })
    );
    assert_eq!(p["set"][0][0], false, "parameters are read-only: {p}");
    assert!(
        p["set"][0][1]
            .as_str()
            .is_some_and(|m| m.contains("read-only")),
        "{p}"
    );
    assert_eq!(
        p["frame_id_after"], "world",
        "a refused set changes nothing"
    );
    println!(
        "simulation_interfaces from rclpy: 8 services in the graph; 31 calls, 12 refused with a \
         reason and nothing changed; entity state = engine, SetEntityState moves the plate; paused runs stand still; reset and stop rebuild the initial \
         state bit for bit (the 5 steps after a reset = the first 5 = in-process); quit ends the run; the node's options read as ROS parameters, read-only"
    );
}

#[test]
fn rclpy_pose_and_twist_commands_move_the_plate_on_an_external_clock_and_stale_ones_are_ignored() {
    require_ros2_python();
    let out = out_dir("rclpy_commands");
    let text = run_script(
        Net::Private(44),
        &out,
        "\"$NODE\" \"$SCENES/plate_bed.toml\" --external-clock --windows 20 --status-every 1 --max-age 0.001 &\nN=$!\n\
         \"$RPY\" rclpy_command_peer.py > \"$OUT/peer.out\" || { kill $N; wait $N; exit 1; }\nwait $N",
    );
    let r = result(&out.join("peer.out"));
    assert_eq!(r["held_at_start"], 0, "no step before the clock moves");
    assert_eq!(
        r["held_at_10"], 10,
        "the clock at 10 windows holds the node"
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
    let n = r["received"].as_u64().unwrap_or(0);
    assert!((1..=2).contains(&n), "commands applied: {n}");
    assert_eq!(node_summary(&text).windows, 20);
    println!(
        "rclpy commands: /clock holds the node at 0 and 10 windows; PoseStamped/TwistStamped \
         move the plate from window 10; a stale pose ignored"
    );
}

#[test]
fn a_slow_rclpy_subscriber_loses_no_contact_array_and_a_lossy_one_finds_its_loss_by_seq() {
    require_ros2_python();
    let out = out_dir("rclpy_slow");
    run_script(
        Net::Private(45),
        &out,
        "for run in reliable lossy; do\n\
         if [ $run = lossy ]; then flag=--lossy; else flag=; fi\n\
         \"$RPY\" rclpy_slow_peer.py --delay 0.002 $flag > \"$OUT/peer_$run.out\" &\nP=$!\n\
         \"$NODE\" \"$SCENES/plate_bed.toml\" --windows 500 --cloud-every 0 --wait-subscribers 1\n\
         wait $P\ndone",
    );
    for run in ["reliable", "lossy"] {
        let r = result(&out.join(format!("peer_{run}.out")));
        assert_eq!(r["published"], 500, "{run}: {r}");
        let (rx, lost) = (
            r["received"].as_u64().unwrap_or(0),
            r["lost"].as_u64().unwrap_or(u64::MAX),
        );
        assert_eq!(rx + lost, 500, "{run}: {r}");
        assert_eq!(r["duplicates"], 0, "{run}: {r}");
        let found: u64 = ["lost_at_start", "lost_in_gaps", "lost_at_end"]
            .iter()
            .map(|k| r[*k].as_u64().unwrap_or(0))
            .sum();
        assert_eq!(found, lost, "{run}: every loss found by seq: {r}");
        if run == "lossy" {
            assert!(
                lost > 0,
                "a best-effort keep-last-1 reader at 2 ms/array loses: {r}"
            );
        } else {
            assert_eq!(lost, 0, "reliable, keep all: {r}");
        }
        println!(
            "rclpy slow subscriber (2 ms per array), {run}: received {rx} of 500, lost {lost}, found by seq {found}"
        );
    }
}

/// The dig-cycle example master (`ros/examples/dig_cycle.py`, rclpy) drives the excavator
/// bucket (`scenes/excavator_bucket.toml`, at coarse factor 3 here to keep the test short)
/// through its whole cycle in lockstep: every window's wrench on the bucket, and the node's
/// final state digest, are bit for bit those of the same node following the scene's motion
/// table itself (the master run again with `--follow-table`, sending no pose); the wrench is
/// finite and real (the soil pushed back), and the example wrote its PNG and CSV.
#[test]
fn dig_cycle_master_over_rclpy_lockstep_is_bit_identical_to_the_motion_table_and_plots_it() {
    require_ros2_python();
    let out = out_dir("dig_cycle");
    let scenes = root().join("../scenes");
    let text = std::fs::read_to_string(scenes.join("excavator_bucket.toml")).expect("scene");
    assert_eq!(
        text.matches("factor = 2.0").count(),
        1,
        "the shipped factor"
    );
    let text = text.replacen("factor = 2.0", "factor = 3.0", 1);
    std::fs::write(out.join("bucket.toml"), text).expect("scene copy");
    std::fs::create_dir_all(out.join("meshes")).expect("meshes folder");
    for m in ["bucket.stl", "bucket_inside.stl"] {
        std::fs::copy(scenes.join("meshes").join(m), out.join("meshes").join(m)).expect("mesh");
    }
    let example = root().join("examples/dig_cycle.py");
    let script = format!(
        "S=\"$OUT/bucket.toml\"\n\
         \"$NODE\" \"$S\" --mode lockstep --windows 2381 --idle-timeout 60 &\nN=$!\n\
         \"$RPY\" {ex} --scene \"$S\" --png \"$OUT/dig.png\" --csv \"$OUT/dig.csv\" > \"$OUT/master.out\"\nwait $N\n\
         \"$NODE\" \"$S\" --mode lockstep --windows 2381 --idle-timeout 60 &\nN=$!\n\
         \"$RPY\" {ex} --scene \"$S\" --follow-table > \"$OUT/table.out\"\nwait $N",
        ex = example.display()
    );
    let text = run_script(Net::Private(43), &out, &script);
    let (master, table) = (
        result(&out.join("master.out")),
        result(&out.join("table.out")),
    );
    let nodes = node_summaries(&text);
    assert_eq!(nodes.len(), 2, "two node runs in:\n{text}");
    let windows = master["windows"].as_u64().expect("windows");
    assert_eq!(
        windows, 2381,
        "the whole cycle: 2.5 s in windows of 10 × 1.05e-4 s"
    );
    assert_eq!(table["windows"], windows);
    let (a, b) = (
        master["wrench"].as_array().expect("wrench"),
        table["wrench"].as_array().expect("wrench"),
    );
    assert_eq!(a.len(), b.len());
    for (n, (x, y)) in a.iter().zip(b).enumerate() {
        assert_eq!(x, y, "window {n}: wrench master vs table (bits)");
    }
    assert_eq!(
        nodes[0].digest, nodes[1].digest,
        "final state: master vs table"
    );
    assert_eq!(nodes[0].windows, windows);
    let peak = master["peak_force_N"].as_f64().expect("peak");
    assert!(peak.is_finite() && peak > 5.0, "peak force {peak} N");
    let png = std::fs::read(out.join("dig.png")).expect("the PNG");
    assert!(
        png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000,
        "a PNG plot"
    );
    let csv = std::fs::read_to_string(out.join("dig.csv")).expect("the CSV");
    assert_eq!(csv.lines().count() as u64, windows + 1, "a row per window");
    println!(
        "dig cycle over rclpy lockstep: {windows} windows, wrench bit-identical to the motion \
         table's run at every window, digest {} both · peak force {peak:.1} N · real-time \
         factor {:.3} (master) / {:.3} (table) · resent {}",
        nodes[0].digest,
        master["real_time_factor"].as_f64().unwrap_or(f64::NAN),
        table["real_time_factor"].as_f64().unwrap_or(f64::NAN),
        master["resent"]
    );
}
