//! Transport tests: ordering and headers, partial blocks, forced sequence gaps, run isolation,
//! cleanup, spin and event modes, deadlines without a publisher and dead-peer detection.
//!
//! Ports are not `Send`, so every thread creates its own `RunIpc` and ports. A test that needs
//! another process re-executes this test binary selecting itself by name, with the role the child
//! plays and its parameters in environment variables; the test's first line hands the child
//! process to that role ([`run_as_child`]), so no helper is counted as a test. No test asserts on
//! wall-clock durations.

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use rigloop_rig::{Phase, PlayRequest};
use rigloop_runtime::{
    cleanup, cleanup_stale_runs, prefix_for, root_dir_for, BlockHeader, BlockPublisher, Channel, IpcError, RunIpc,
    ServiceSpec, WaitMode,
};

/// Set in a child process: the role it plays (`gap-publisher`, `sleeper`).
const CHILD_ROLE_ENV: &str = "RIGLOOP_TEST_CHILD_ROLE";
/// Set in a child process: the run it joins (hex).
const CHILD_RUN_ENV: &str = "RIGLOOP_TEST_CHILD_RUN";
/// Tells a child helper publisher which sequence number to skip.
const CHILD_SKIP_ENV: &str = "RIGLOOP_TEST_CHILD_SKIP";
const PLAY: PlayRequest = PlayRequest { phase: Phase::Iteration, cycle: 7, lead_in: 0, measured: 1 };
const SPEC: ServiceSpec = ServiceSpec { block: 8, channels: 3, buffer: 16 };

fn deadline() -> Instant {
    Instant::now() + Duration::from_secs(10)
}

fn value(seq: u64, row: usize, ch: usize) -> f64 {
    seq as f64 * 1000.0 + row as f64 * 10.0 + ch as f64
}

/// Publishes `n` blocks of [`SPEC`]; the last one partial with 5 valid rows.
fn publish_blocks(publisher: &mut BlockPublisher, n: u32) {
    for i in 0..n {
        let last = i + 1 == n;
        publisher
            .publish_with(|h, s| {
                *h = BlockHeader::signal(&PLAY, 0, i, n, if last { 5 } else { SPEC.block as u32 });
                for row in 0..h.valid_samples as usize {
                    for ch in 0..SPEC.channels {
                        s[row * SPEC.channels + ch] = value(i as u64, row, ch);
                    }
                }
            })
            .expect("publish");
    }
}

fn check_block(run_id: u64, n: u32, i: u32, h: &BlockHeader, samples: &[f64], valid: &[f64]) {
    let last = i + 1 == n;
    assert_eq!(h.run_id, run_id);
    assert_eq!(h.sequence, i as u64);
    assert_eq!(h.block_index, i);
    assert_eq!(h.cycle, 7);
    assert_eq!(h.phase(), Ok(Phase::Iteration));
    assert_eq!(h.channels, SPEC.channels as u32);
    assert_eq!(h.blocks_per_cycle, n);
    assert!(h.publish_ns > 0);
    assert_eq!(samples.len(), SPEC.slice_len());
    let rows = if last { 5 } else { SPEC.block };
    assert_eq!(h.valid_samples as usize, rows);
    assert_eq!(h.has_flag(BlockHeader::FLAG_LAST_BLOCK_OF_CYCLE), last);
    assert_eq!(valid.len(), rows * SPEC.channels);
    for row in 0..SPEC.block {
        for ch in 0..SPEC.channels {
            let want = if row < rows { value(i as u64, row, ch) } else { 0.0 };
            assert_eq!(samples[row * SPEC.channels + ch], want);
        }
    }
}

/// Asserts that nothing of run `run_id` is left in /dev/shm or its root path.
fn assert_clean(run_id: u64) {
    let left = rigloop_testkit::shm_entries(&prefix_for(run_id));
    assert!(left.is_empty(), "left in /dev/shm: {left:?}");
    assert!(!root_dir_for(run_id).exists(), "root dir left behind");
}

/// Subscriber thread + publisher on the calling thread, `n` blocks, then cleanup.
fn roundtrip(wait: WaitMode, n: u32) {
    let run_id = RunIpc::fresh_run_id();
    let sub = std::thread::spawn(move || {
        let run = RunIpc::new(run_id, "sub").expect("sub node");
        let mut sub = run.subscriber(Channel::Drive, SPEC).expect("subscriber");
        for i in 0..n {
            let block = sub.receive(wait, deadline()).expect("receive").expect("block before deadline");
            check_block(run_id, n, i, block.header(), block.samples(), block.valid());
        }
        // nothing more than what was sent
        assert!(sub.try_receive().expect("try_receive").is_none());
    });
    {
        let run = RunIpc::new(run_id, "pub").expect("pub node");
        let mut publisher = run.publisher(Channel::Drive, SPEC).expect("publisher");
        publisher.wait_for_peers(1, Duration::from_secs(10)).expect("handshake");
        publish_blocks(&mut publisher, n);
        sub.join().expect("subscriber thread");
    }
    cleanup(run_id).expect("cleanup");
    assert_clean(run_id);
}

#[test]
fn spin_blocks_arrive_in_order_with_partial_last_block() {
    roundtrip(WaitMode::Spin, 6);
}

#[test]
fn event_blocks_arrive_in_order_with_partial_last_block() {
    roundtrip(WaitMode::Event, 6);
}

#[test]
fn first_block_after_handshake_is_never_lost() {
    for _ in 0..20 {
        roundtrip(WaitMode::Spin, 1);
    }
}

#[test]
fn receive_without_publisher_times_out() {
    let run_id = RunIpc::fresh_run_id();
    {
        let run = RunIpc::new(run_id, "lonely").expect("node");
        for wait in [WaitMode::Spin, WaitMode::Event] {
            let mut sub = run.subscriber(Channel::Response, SPEC).expect("subscriber");
            let got = sub.receive(wait, Instant::now() + Duration::from_millis(50)).expect("receive");
            assert!(got.is_none());
        }
        assert!(run.dead_peers().expect("dead peers").is_empty());
        let err = run
            .publisher(Channel::Response, SPEC)
            .expect("publisher")
            .wait_for_peers(5, Duration::from_millis(20))
            .expect_err("only one subscriber can be there");
        assert!(matches!(err, IpcError::HandshakeTimeout { expected: 5, .. }));
    }
    cleanup(run_id).expect("cleanup");
    assert_clean(run_id);
}

#[test]
fn two_runs_at_once_do_not_interfere() {
    let ids = [RunIpc::fresh_run_id(), RunIpc::fresh_run_id()];
    let handles: Vec<_> = ids
        .iter()
        .enumerate()
        .map(|(k, &run_id)| {
            std::thread::spawn(move || {
                let run = RunIpc::new(run_id, "both").expect("node");
                let mut sub = run.subscriber(Channel::Drive, SPEC).expect("sub");
                let mut publisher = run.publisher(Channel::Drive, SPEC).expect("pub");
                publisher.wait_for_peers(1, Duration::from_secs(10)).expect("handshake");
                for _ in 0..50 {
                    publisher.publish_with(|_, s| s.fill(k as f64)).expect("publish");
                    let b = sub.receive(WaitMode::Spin, deadline()).expect("receive").expect("block");
                    assert_eq!(b.header().run_id, run_id);
                    assert!(b.samples().iter().all(|&v| v == k as f64));
                }
                assert!(sub.try_receive().expect("try").is_none());
                assert_eq!(sub.expected_sequence(), 50);
            })
        })
        .collect();
    for h in handles {
        h.join().expect("run thread");
    }
    for id in ids {
        cleanup(id).expect("cleanup");
        assert_clean(id);
    }
}

#[test]
fn invalid_valid_samples_is_rejected_without_using_a_sequence_number() {
    let run_id = RunIpc::fresh_run_id();
    {
        let run = RunIpc::new(run_id, "bad").expect("node");
        let mut publisher = run.publisher(Channel::EstimatorStats, SPEC).expect("pub");
        let err = publisher.publish_with(|h, _| h.valid_samples = 9).expect_err("too many rows");
        assert!(matches!(err, IpcError::InvalidHeader { .. }));
        assert_eq!(publisher.next_sequence(), 0);
    }
    cleanup(run_id).expect("cleanup");
    assert_clean(run_id);
}

/// Starts this test binary again running only `test`, as a child in the role `role` of run
/// `run_id`.
fn spawn_child(test: &str, role: &str, run_id: u64, extra_env: &[(&str, &str)]) -> Child {
    let exe = std::env::current_exe().expect("test binary path");
    let mut cmd = Command::new(exe);
    cmd.args([test, "--exact", "--nocapture", "--test-threads=1"])
        .env(CHILD_ROLE_ENV, role)
        .env(CHILD_RUN_ENV, format!("{run_id:x}"))
        .env_remove(CHILD_SKIP_ENV)
        .stdout(Stdio::null());
    for (k, v) in extra_env {
        cmd.env(k, v);
    }
    cmd.spawn().expect("spawn child test process")
}

/// In a child process started by [`spawn_child`]: plays its role and returns true (the test
/// then returns at once). In the test process itself: false.
fn run_as_child() -> bool {
    let Ok(role) = std::env::var(CHILD_ROLE_ENV) else { return false };
    let hex = std::env::var(CHILD_RUN_ENV).expect("a child process is given its run");
    let run_id = u64::from_str_radix(&hex, 16).expect("the run id is hex");
    match role.as_str() {
        "gap-publisher" => gap_publisher(run_id),
        "sleeper" => sleeper(run_id),
        other => panic!("unknown child role {other:?}"),
    }
    true
}

/// Child role: publishes 5 blocks after the handshake (skipping the sequence number
/// `CHILD_SKIP_ENV` names), then waits for the subscriber to leave.
fn gap_publisher(run_id: u64) {
    let run = RunIpc::new(run_id, "gap-pub").expect("node");
    let mut publisher = run.publisher(Channel::Drive, SPEC).expect("publisher");
    publisher.skip_sequence(std::env::var(CHILD_SKIP_ENV).ok().and_then(|v| v.parse().ok()));
    publisher.wait_for_peers(1, Duration::from_secs(10)).expect("handshake");
    publish_blocks(&mut publisher, 5);
    let start = Instant::now();
    while publisher.subscriber_count() > 0 && start.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Child role: joins the run with a publisher and sleeps until killed.
fn sleeper(run_id: u64) {
    let run = RunIpc::new(run_id, "sleeper").expect("node");
    let _publisher = run.publisher(Channel::Response, SPEC).expect("publisher");
    std::thread::sleep(Duration::from_secs(30));
}

#[test]
fn forced_sequence_gap_is_reported() {
    if run_as_child() {
        return;
    }
    let run_id = RunIpc::fresh_run_id();
    {
        let run = RunIpc::new(run_id, "gap-sub").expect("node");
        let mut sub = run.subscriber(Channel::Drive, SPEC).expect("subscriber");
        let mut child =
            spawn_child("forced_sequence_gap_is_reported", "gap-publisher", run_id, &[(CHILD_SKIP_ENV, "2")]);
        for seq in 0..2 {
            let b = sub.receive(WaitMode::Event, deadline()).expect("receive").expect("block");
            assert_eq!(b.header().sequence, seq);
        }
        match sub.receive(WaitMode::Event, deadline()) {
            Err(e @ IpcError::SequenceGap { .. }) => {
                assert_eq!(e.lost_blocks(), Some(1), "{e}");
                let IpcError::SequenceGap { service, expected, got } = e else { unreachable!() };
                assert_eq!(service, run.service_name(Channel::Drive));
                assert_eq!((expected, got), (2, 3));
            }
            other => panic!("expected a sequence gap, got {other:?}"),
        }
        // the stream continues after the gap
        let b = sub.receive(WaitMode::Event, deadline()).expect("receive after gap").expect("block");
        assert_eq!(b.header().sequence, 4);
        drop(b);
        drop(sub);
        assert!(child.wait().expect("child exit").success());
    }
    cleanup(run_id).expect("cleanup");
    assert_clean(run_id);
}

#[test]
fn killed_peer_is_detected_and_cleaned() {
    if run_as_child() {
        return;
    }
    let run_id = RunIpc::fresh_run_id();
    let mut child = spawn_child("killed_peer_is_detected_and_cleaned", "sleeper", run_id, &[]);
    {
        let run = RunIpc::new(run_id, "watcher").expect("node");
        let mut sub = run.subscriber(Channel::Response, SPEC).expect("subscriber");
        sub.wait_for_peers(1, Duration::from_secs(10)).expect("child publisher appears");
        assert_eq!(run.alive_peers().expect("alive").len(), 1);
        child.kill().expect("SIGKILL child");
        child.wait().expect("reap child");
        // the peer sends nothing: the receive ends at its deadline, and the node is dead
        let got = sub.receive(WaitMode::Spin, Instant::now() + Duration::from_millis(20)).expect("receive");
        assert!(got.is_none());
        let dead = run.dead_peers().expect("dead peers");
        assert_eq!(dead.len(), 1);
        assert_eq!(dead[0].name, "sleeper");
        assert!(run.alive_peers().expect("alive").is_empty());
        // iceoryx2's own dead-node cleanup sometimes leaves a killed node listed as dead even
        // after repeated passes (seen in about one run in five); what matters is that the run's
        // cleanup below removes every file of it, which assert_clean checks.
    }
    cleanup(run_id).expect("cleanup");
    assert_clean(run_id);
}

#[test]
fn stale_run_of_killed_process_is_cleaned_at_start() {
    if run_as_child() {
        return;
    }
    let run_id = RunIpc::fresh_run_id();
    let mut child = spawn_child("stale_run_of_killed_process_is_cleaned_at_start", "sleeper", run_id, &[]);
    // wait until the child's node exists, observing only through the file system
    let start = Instant::now();
    loop {
        let config = RunIpc::config_for(run_id).expect("config");
        let mut n = 0;
        iceoryx2::node::Node::<iceoryx2::prelude::ipc::Service>::list(&config, |_| {
            n += 1;
            iceoryx2::prelude::CallbackProgression::Continue
        })
        .expect("list");
        if n > 0 {
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(10), "child never started");
        std::thread::sleep(Duration::from_millis(5));
    }
    // a live run is never touched
    assert!(!cleanup_stale_runs().expect("stale").contains(&run_id));
    child.kill().expect("SIGKILL child");
    child.wait().expect("reap child");
    assert!(cleanup_stale_runs().expect("stale").contains(&run_id));
    assert_clean(run_id);
}
