//! A lockstep master written in Rust, for measuring the coupling round trip without a Python
//! peer's overhead, and a contact-array counter for burst measurements. Also an example of
//! driving Demeter from a Rust robot or machine simulator.
//!
//! ```sh
//! # DDS (inside a private network namespace, as the tests do):
//! demeter-ros ros/tests/scenes/plate_bed.toml --mode lockstep --windows 2000 &
//! cargo run -p demeter-ros --example master -- lockstep --transport dds --windows 2000
//! # shared memory:
//! demeter-ros ros/tests/scenes/plate_bed.toml --transport shm --shm-prefix m_ --mode lockstep --windows 2000 &
//! cargo run -p demeter-ros --example master -- lockstep --transport shm --shm-prefix m_ --windows 2000
//! # contact arrays of a free run:
//! cargo run -p demeter-ros --example master -- contacts --expected 1000
//! ```
//! It drives the plate of `plate_bed.toml` up and down (0.5 mm, 50 Hz) and prints the round
//! trip per window (p50, p99, max) in microseconds.

use demeter_msgs::shm::{CouplingPacket, name_bytes};
use demeter_msgs::{BodyCoupling, ContactForceArray, CouplingStep, RosMessage, SimStatus, topics};
use iceoryx2::prelude::*;
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{Context, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile};
use std::time::{Duration, Instant};

const H: f64 = 2e-4;

fn command(window: u64) -> ([f64; 3], [f64; 3]) {
    let t = window as f64 * H;
    let w = 2.0 * std::f64::consts::PI * 50.0;
    (
        [0.025, 0.025, -0.005 + 0.0005 * (w * t).sin()],
        [0.0, 0.0, 0.0005 * w * (w * t).cos()],
    )
}

/// The request for window `w` with the plate's commanded pose and twist.
fn plate_request(w: u64) -> CouplingStep {
    let (p, v) = command(w);
    let mut b = BodyCoupling {
        body: "plate".into(),
        ..BodyCoupling::default()
    };
    (b.pose.position.x, b.pose.position.y, b.pose.position.z) = (p[0], p[1], p[2]);
    (b.twist.linear.x, b.twist.linear.y, b.twist.linear.z) = (v[0], v[1], v[2]);
    CouplingStep {
        seq: w,
        window: w,
        bodies: vec![b],
        ..CouplingStep::default()
    }
}

fn qos(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_secs(1)),
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn percentiles(mut v: Vec<f64>) -> String {
    if v.is_empty() {
        return "no windows".into();
    }
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize] * 1e6;
    format!(
        "{} windows: round trip p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs",
        v.len(),
        at(0.5),
        at(0.99),
        at(1.0)
    )
}

fn node() -> Result<Node, Box<dyn std::error::Error>> {
    let domain: u16 = std::env::var("ROS_DOMAIN_ID")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let dp = DomainParticipantBuilder::new(domain)
        .with_only_networks([std::net::Ipv4Addr::LOCALHOST])
        .build()?;
    let ctx = Context::from_domain_participant(dp)?;
    Ok(ctx.new_node(
        NodeName::new("/", "demeter_master")?,
        NodeOptions::new().enable_rosout(false),
    )?)
}

fn topic<M: RosMessage>(
    node: &mut Node,
    name: &str,
    q: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic, Box<dyn std::error::Error>> {
    let (ns, base) = name.rsplit_once('/').unwrap_or(("/", name));
    let ns = if ns.is_empty() { "/" } else { ns };
    Ok(node.create_topic(
        &Name::new(ns, base)?,
        MessageTypeName::new(M::PACKAGE, M::NAME),
        q,
    )?)
}

fn lockstep_dds(windows: u64) -> Result<(), Box<dyn std::error::Error>> {
    let mut node = node()?;
    let q = qos(100);
    let t_req = topic::<CouplingStep>(&mut node, topics::STEP_REQUEST, &q)?;
    let t_rep = topic::<CouplingStep>(&mut node, topics::STEP_REPLY, &q)?;
    let sq = qos(1).durability(Durability::TransientLocal);
    let t_st = topic::<SimStatus>(&mut node, topics::STATUS, &sq)?;
    let requests = node.create_publisher::<CouplingStep>(&t_req, Some(q.clone()))?;
    let mut replies = node.create_subscription::<CouplingStep>(&t_rep, Some(q))?;
    let status = node.create_subscription::<SimStatus>(&t_st, Some(sq))?;
    // the node is up when its (transient local) status arrives
    let t0 = Instant::now();
    while status.take()?.is_none() {
        if t0.elapsed() > Duration::from_secs(30) {
            return Err("no status from the node".into());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(500));
    let mut poll = Poll::new()?;
    poll.registry()
        .register(&mut replies, Token(0), Interest::READABLE)?;
    let mut events = Events::with_capacity(4);
    let mut rtt = Vec::new();
    for w in 0..windows {
        let req = plate_request(w);
        let t = Instant::now();
        requests.publish(req.clone())?;
        let mut last_send = t;
        'wait: loop {
            poll.poll(&mut events, Some(Duration::from_millis(100)))?;
            while let Some((r, _)) = replies.take()? {
                if r.window == w {
                    break 'wait;
                }
            }
            if last_send.elapsed() > Duration::from_millis(500) {
                requests.publish(req.clone())?;
                last_send = Instant::now();
            }
        }
        rtt.push(t.elapsed().as_secs_f64());
    }
    println!("DDS lockstep (Rust master): {}", percentiles(rtt));
    Ok(())
}

fn lockstep_shm(windows: u64, prefix: &str) -> Result<(), Box<dyn std::error::Error>> {
    let cfg = demeter_ros::shm::config(prefix)?;
    let node = NodeBuilder::new().config(&cfg).create::<ipc::Service>()?;
    let t0 = Instant::now();
    let service = loop {
        match node
            .service_builder(&ServiceName::new(topics::SHM_COUPLING)?)
            .request_response::<CouplingPacket, CouplingPacket>()
            .open()
        {
            Ok(s) => break s,
            Err(_) if t0.elapsed() < Duration::from_secs(30) => {
                std::thread::sleep(Duration::from_millis(20))
            }
            Err(e) => return Err(format!("{e:?}").into()),
        }
    };
    let client = service.client_builder().create()?;
    let mut rtt = Vec::new();
    for w in 0..windows {
        let (p, v) = command(w);
        let mut req = CouplingPacket {
            seq: w,
            window: w,
            sim_time: w as f64 * H,
            n_bodies: 1,
            ..CouplingPacket::default()
        };
        req.bodies[0].name = name_bytes("plate")?;
        req.bodies[0].pose = [p[0], p[1], p[2], 0.0, 0.0, 0.0, 1.0];
        req.bodies[0].twist = [v[0], v[1], v[2], 0.0, 0.0, 0.0];
        let t = Instant::now();
        let pending = client.send_copy(req)?;
        let resp = loop {
            if let Some(r) = pending.receive()? {
                break *r.payload();
            }
            std::thread::yield_now();
        };
        if resp.status != CouplingPacket::OK || resp.window != w {
            return Err(format!("window {w}: status {} ({})", resp.status, resp.message()).into());
        }
        rtt.push(t.elapsed().as_secs_f64());
    }
    println!("iceoryx2 lockstep (Rust master): {}", percentiles(rtt));
    Ok(())
}

fn contacts(expected: u64) -> Result<(), Box<dyn std::error::Error>> {
    let mut node = node()?;
    let q = qos(1000);
    let t = topic::<ContactForceArray>(&mut node, topics::CONTACT_FORCES, &q)?;
    let mut sub = node.create_subscription::<ContactForceArray>(&t, Some(q))?;
    let mut poll = Poll::new()?;
    poll.registry()
        .register(&mut sub, Token(0), Interest::READABLE)?;
    let mut events = Events::with_capacity(4);
    let mut seen = std::collections::BTreeSet::new();
    let mut first = None;
    let mut quiet = Instant::now();
    println!("subscriber ready");
    while quiet.elapsed() < Duration::from_secs(3) && (seen.len() as u64) < expected {
        poll.poll(&mut events, Some(Duration::from_millis(100)))?;
        while let Some((m, _)) = sub.take()? {
            first.get_or_insert_with(Instant::now);
            seen.insert(m.seq);
            quiet = Instant::now();
        }
    }
    let span = first.map_or(0.0, |f| f.elapsed().as_secs_f64());
    let v: Vec<u64> = seen.iter().copied().collect();
    let gaps: u64 = v.windows(2).map(|p| p[1] - p[0] - 1).sum();
    println!(
        "contact arrays: received {} of {expected}, lost {} by sequence number ({} before the first          received, {gaps} in gaps, {} after the last), {:.0} arrays/s",
        seen.len(),
        expected.saturating_sub(seen.len() as u64),
        v.first().copied().unwrap_or(0),
        expected.saturating_sub(v.last().map_or(0, |l| l + 1)),
        seen.len() as f64 / span.max(1e-9)
    );
    Ok(())
}

/// The same lockstep exchange without a transport: the cost of the windows themselves.
fn inprocess(scene: &str, windows: u64) -> Result<(), Box<dyn std::error::Error>> {
    let scene = demeter::scene::Scene::load(std::path::Path::new(scene))?;
    let mut s = demeter_ros::session::Lockstep::new(demeter_ros::exchange::Exchange::new(&scene)?);
    let mut rtt = Vec::new();
    for w in 0..windows {
        let req = plate_request(w);
        let t = Instant::now();
        let out = s.handle(&req);
        rtt.push(t.elapsed().as_secs_f64());
        if !matches!(out, demeter_ros::session::Outcome::Stepped(_)) {
            return Err(format!("window {w}: {out:?}").into());
        }
    }
    println!(
        "in-process lockstep: {} · final digest {:016x}",
        percentiles(rtt),
        s.exchange.digest()
    );
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let windows: u64 = arg(&args, "--windows")
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000);
    match args.get(1).map(String::as_str) {
        Some("lockstep") => match arg(&args, "--transport").as_deref() {
            Some("shm") => lockstep_shm(
                windows,
                &arg(&args, "--shm-prefix").unwrap_or_else(|| "demeter_".into()),
            ),
            _ => lockstep_dds(windows),
        },
        Some("inprocess") => inprocess(
            &arg(&args, "--scene").unwrap_or_else(|| "ros/tests/scenes/plate_bed.toml".into()),
            windows,
        ),
        Some("contacts") => contacts(
            arg(&args, "--expected")
                .and_then(|s| s.parse().ok())
                .unwrap_or(1000),
        ),
        _ => Err("usage: master lockstep [--transport dds|shm] [--windows N] [--shm-prefix P] | contacts [--expected N]".into()),
    }
}
