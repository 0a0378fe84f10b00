//! Block publisher and subscriber: zero-copy `[f64]` blocks with a [`BlockHeader`] user header,
//! publisher-assigned sequence numbers, spin or event wake-up, and a connection handshake.

use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use iceoryx2::waitset::WaitSetRunResult;

use super::run::{monotonic_ns, RunIpc};
use super::{ice, invalid_name, IpcError, Result};
use rigloop_launch::WaitMode;
use rigloop_protocol::{BlockHeader, Channel, ServiceSpec};

/// Polls of [`WaitMode::Spin`] before it starts yielding the CPU between polls (a few µs).
const SPIN_BEFORE_YIELD: u32 = 4096;

fn service_name(name: &str) -> Result<ServiceName> {
    ServiceName::new(name).map_err(invalid_name(name))
}

fn open_pubsub(
    run: &RunIpc,
    name: &ServiceName,
    spec: ServiceSpec,
) -> Result<PubSubFactory<ipc::Service, [f64], BlockHeader>> {
    run.node()
        .service_builder(name)
        .publish_subscribe::<[f64]>()
        .user_header::<BlockHeader>()
        .subscriber_max_buffer_size(spec.buffer.max(1))
        .history_size(0)
        // No block may be lost: a full subscriber queue holds the publisher back (see the
        // publisher's backpressure strategy) instead of overwriting the oldest block.
        .enable_safe_overflow(false)
        .open_or_create()
        .map_err(ice("publish_subscribe open_or_create"))
}

fn open_event(run: &RunIpc, name: &ServiceName) -> Result<EventFactory<ipc::Service>> {
    run.node().service_builder(name).event().open_or_create().map_err(ice("event open_or_create"))
}

/// Polls `count()` until it reaches `expected` or `timeout` passes (handshake helper).
fn wait_for_count(service: &str, expected: usize, timeout: Duration, mut count: impl FnMut() -> usize) -> Result<()> {
    let start = Instant::now();
    loop {
        let found = count();
        if found >= expected {
            return Ok(());
        }
        if start.elapsed() >= timeout {
            return Err(IpcError::HandshakeTimeout { service: service.to_string(), expected, found });
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

impl RunIpc {
    /// Creates the publisher of `channel`; it notifies event-mode subscribers after every block.
    pub fn publisher(&self, channel: Channel, spec: ServiceSpec) -> Result<BlockPublisher> {
        BlockPublisher::new(self, &self.service_name(channel), spec)
    }

    /// Creates a subscriber of `channel` (with its event listener, for either wait mode).
    pub fn subscriber(&self, channel: Channel, spec: ServiceSpec) -> Result<BlockSubscriber> {
        BlockSubscriber::new(self, &self.service_name(channel), spec)
    }
}

/// Publishes blocks of one service, writing each straight into a loaned shared-memory sample.
///
/// Not `Send`: create it on the thread that publishes.
pub struct BlockPublisher {
    name: String,
    run_id: u64,
    spec: ServiceSpec,
    pubsub: PubSubFactory<ipc::Service, [f64], BlockHeader>,
    publisher: Publisher<ipc::Service, [f64], BlockHeader>,
    _event: EventFactory<ipc::Service>,
    notifier: Notifier<ipc::Service>,
    next_sequence: u64,
    skip_sequence: Option<u64>,
}

/// The `Debug` form of a port: its service, its shape and the sequence number it is at.
fn fmt_port(
    f: &mut std::fmt::Formatter<'_>,
    port: &str,
    (service, spec): (&str, &ServiceSpec),
    (what, sequence): (&str, u64),
) -> std::fmt::Result {
    f.debug_struct(port).field("service", &service).field("spec", spec).field(what, &sequence).finish()
}

impl std::fmt::Debug for BlockPublisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        fmt_port(f, "BlockPublisher", (&self.name, &self.spec), ("next_sequence", self.next_sequence))
    }
}

impl BlockPublisher {
    /// Opens (or creates) the block service `name` and its event service and creates the
    /// publisher with a fixed slice length of `spec.block * spec.channels`.
    pub fn new(run: &RunIpc, name: &str, spec: ServiceSpec) -> Result<Self> {
        let sname = service_name(name)?;
        let pubsub = open_pubsub(run, &sname, spec)?;
        let publisher = pubsub
            .publisher_builder()
            .initial_max_slice_len(spec.slice_len().max(1))
            .backpressure_strategy(iceoryx2::prelude::BackpressureStrategy::RetryUntilDelivered)
            .create()
            .map_err(ice("publisher create"))?;
        let event = open_event(run, &sname)?;
        let notifier = event.notifier_builder().create().map_err(ice("notifier create"))?;
        Ok(Self {
            name: name.to_string(),
            run_id: run.run_id(),
            spec,
            pubsub,
            publisher,
            _event: event,
            notifier,
            next_sequence: 0,
            skip_sequence: None,
        })
    }

    /// Fault injection for tests: this publisher will skip sequence number `sequence`, so its
    /// subscribers must report a gap.
    pub fn skip_sequence(&mut self, sequence: Option<u64>) {
        self.skip_sequence = sequence;
    }

    /// The full service name.
    pub fn service(&self) -> &str {
        &self.name
    }

    /// The service shape.
    pub fn spec(&self) -> ServiceSpec {
        self.spec
    }

    /// The sequence number the next published block will carry.
    pub fn next_sequence(&self) -> u64 {
        self.next_sequence
    }

    /// Number of subscribers currently registered on the service.
    pub fn subscriber_count(&self) -> usize {
        self.pubsub.dynamic_config().number_of_subscribers()
    }

    /// Handshake: waits until at least `expected` subscribers are registered, then connects to
    /// them, so that no block published afterwards is lost to lazy connection.
    ///
    /// A subscriber is registered only after all its resources exist, and
    /// `update_connections` then creates the publisher-to-subscriber queues; every later sample is
    /// delivered. Errors with [`IpcError::HandshakeTimeout`] when `timeout` passes first.
    pub fn wait_for_peers(&self, expected: usize, timeout: Duration) -> Result<()> {
        let pubsub = &self.pubsub;
        wait_for_count(&self.name, expected, timeout, || pubsub.dynamic_config().number_of_subscribers())?;
        self.publisher.update_connections().map_err(ice("Publisher::update_connections"))?;
        self.notifier.update_connections().map_err(ice("Notifier::update_connections"))
    }

    /// Loans a sample, lets `fill` write the header and the samples in place, then publishes it
    /// and notifies event-mode subscribers. Returns what `fill` returned.
    ///
    /// `fill` gets a header pre-set with `run_id`, `channels` and `valid_samples = block` and the
    /// full `block * channels` slice (channels interleaved). It sets the cycle, phase, block index,
    /// flags and, for a partial block, `valid_samples`; the publisher then overwrites `run_id`,
    /// `channels`, `sequence` and `publish_ns` and zeroes the slice beyond the valid rows (so no
    /// stale data from an earlier block is ever visible). Nothing is allocated per block.
    ///
    /// If `valid_samples > block` the block is not sent, no sequence number is used, and
    /// [`IpcError::InvalidHeader`] is returned.
    pub fn publish_with<R>(&mut self, fill: impl FnOnce(&mut BlockHeader, &mut [f64]) -> R) -> Result<R> {
        let len = self.spec.slice_len();
        let uninit = self.publisher.loan_slice_uninit(len).map_err(ice("Publisher::loan_slice_uninit"))?;
        // SAFETY: the payload lives in a POSIX shared-memory segment that the kernel zero-fills
        // when it is created and that afterwards only ever holds values written through this type
        // (f64 blocks); its bytes are therefore initialised, and every bit pattern is a valid
        // f64. Viewing it as `[f64]` avoids a full memset per block (`loan_slice` would do one).
        let mut sample = unsafe { uninit.assume_init() };
        let mut header = BlockHeader {
            run_id: self.run_id,
            valid_samples: self.spec.block as u32,
            channels: self.spec.channels as u32,
            ..BlockHeader::default()
        };
        let out = fill(&mut header, sample.payload_mut());
        let valid = header.valid_samples as usize;
        if valid > self.spec.block {
            return Err(IpcError::InvalidHeader {
                service: self.name.clone(),
                reason: format!("valid_samples {valid} exceeds the block length {}", self.spec.block),
            });
        }
        let payload = sample.payload_mut();
        let used = valid * self.spec.channels;
        if used < payload.len() {
            payload[used..].fill(0.0);
        }
        let mut sequence = self.next_sequence;
        if self.skip_sequence == Some(sequence) {
            sequence += 1;
        }
        self.next_sequence = sequence + 1;
        header.run_id = self.run_id;
        header.channels = self.spec.channels as u32;
        header.sequence = sequence;
        header.publish_ns = monotonic_ns();
        *sample.user_header_mut() = header;
        sample.send().map_err(ice("SampleMut::send"))?;
        self.notifier.notify().map_err(ice("Notifier::notify"))?;
        Ok(out)
    }
}

/// One received block, borrowed from shared memory; the sample is released when it is dropped.
pub struct Block {
    sample: Sample<ipc::Service, [f64], BlockHeader>,
    channels: usize,
}

impl std::fmt::Debug for Block {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Block").field("header", self.header()).finish_non_exhaustive()
    }
}

impl Block {
    /// The block's header.
    pub fn header(&self) -> &BlockHeader {
        self.sample.user_header()
    }

    /// The full fixed-length payload (`block * channels`, channels interleaved); rows past
    /// `valid_samples` are zero.
    pub fn samples(&self) -> &[f64] {
        self.sample.payload()
    }

    /// Only the valid rows: the first `valid_samples * channels` values.
    pub fn valid(&self) -> &[f64] {
        let p = self.sample.payload();
        let n = (self.header().valid_samples as usize * self.channels).min(p.len());
        &p[..n]
    }
}

/// Receives the blocks of one service, checking payload length and sequence continuity.
///
/// Not `Send`: create it on the thread that receives.
pub struct BlockSubscriber {
    name: String,
    spec: ServiceSpec,
    pubsub: PubSubFactory<ipc::Service, [f64], BlockHeader>,
    subscriber: Subscriber<ipc::Service, [f64], BlockHeader>,
    _event: EventFactory<ipc::Service>,
    listener: Listener<ipc::Service>,
    waitset: WaitSet<ipc::Service>,
    signal_mode: SignalHandlingMode,
    expected_sequence: u64,
    spin_budget: Duration,
    duty: Option<crate::wait::DutyGuard>,
}

impl std::fmt::Debug for BlockSubscriber {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        fmt_port(f, "BlockSubscriber", (&self.name, &self.spec), ("expected_sequence", self.expected_sequence))
    }
}

impl BlockSubscriber {
    /// Opens (or creates) the block service `name` and creates a subscriber with a queue of
    /// `spec.buffer` blocks and its event listener. The listener exists from the start in both
    /// wait modes: spin mode falls back to it when the publisher stays silent, and a listener
    /// created later would miss the notifier's connection made at the handshake.
    pub fn new(run: &RunIpc, name: &str, spec: ServiceSpec) -> Result<Self> {
        let sname = service_name(name)?;
        let pubsub = open_pubsub(run, &sname, spec)?;
        let subscriber =
            pubsub.subscriber_builder().buffer_size(spec.buffer.max(1)).create().map_err(ice("subscriber create"))?;
        let event = open_event(run, &sname)?;
        let listener = event.listener_builder().create().map_err(ice("listener create"))?;
        let signal_mode = run.node().signal_handling_mode();
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(signal_mode)
            .create::<ipc::Service>()
            .map_err(ice("WaitSetBuilder::create"))?;
        Ok(Self {
            name: name.to_string(),
            spec,
            pubsub,
            subscriber,
            _event: event,
            listener,
            waitset,
            signal_mode,
            expected_sequence: 0,
            spin_budget: Duration::from_nanos(crate::wait::NORMAL_SPIN_BUDGET_NS),
            duty: None,
        })
    }

    /// The full service name.
    pub fn service(&self) -> &str {
        &self.name
    }

    /// The service shape.
    pub fn spec(&self) -> ServiceSpec {
        self.spec
    }

    /// Tells the subscriber whether its thread runs under a real-time policy (call it after
    /// [`crate::realtime::harden`]): then [`WaitMode::Spin`] busy-polls at most
    /// [`crate::wait::RT_SPIN_BUDGET_NS`] per receive, and only while a
    /// [`crate::wait::DutyGuard`] finds the thread's CPU share below
    /// [`crate::wait::DUTY_LIMIT`], before it blocks on the event, so that a `SCHED_FIFO`
    /// receiver never runs into the kernel's real-time throttling (`docs/cli.md`, `--rt`).
    /// Otherwise the budget is [`crate::wait::NORMAL_SPIN_BUDGET_NS`], with no guard.
    pub fn set_realtime(&mut self, realtime: bool) {
        self.spin_budget = Duration::from_nanos(crate::wait::spin_budget_ns(realtime));
        self.duty = realtime.then(crate::wait::DutyGuard::new);
    }

    /// How this subscriber's [`WaitMode::Spin`] waits: its spin budget (see
    /// [`BlockSubscriber::set_realtime`]).
    pub fn spin_budget(&self) -> Duration {
        self.spin_budget
    }

    /// The sequence number the next block must carry.
    pub fn expected_sequence(&self) -> u64 {
        self.expected_sequence
    }

    /// Sets the next expected sequence number (after a publisher restart during recovery).
    pub fn reset_sequence(&mut self, next: u64) {
        self.expected_sequence = next;
    }

    /// Number of publishers currently registered on the service.
    pub fn publisher_count(&self) -> usize {
        self.pubsub.dynamic_config().number_of_publishers()
    }

    /// Handshake from the receiving side: waits until at least `expected` publishers are
    /// registered and connects to them; [`IpcError::HandshakeTimeout`] when `timeout` passes.
    pub fn wait_for_peers(&self, expected: usize, timeout: Duration) -> Result<()> {
        let pubsub = &self.pubsub;
        wait_for_count(&self.name, expected, timeout, || pubsub.dynamic_config().number_of_publishers())?;
        self.subscriber.update_connections().map_err(ice("Subscriber::update_connections"))
    }

    /// Takes the next block if one is queued, without waiting.
    ///
    /// Errors with [`IpcError::SequenceGap`] when blocks were lost (the offending block is
    /// dropped and the expected sequence continues after it) and [`IpcError::PayloadLength`] when
    /// the publisher used another block shape.
    pub fn try_receive(&mut self) -> Result<Option<Block>> {
        let Some(sample) = self.subscriber.receive().map_err(ice("Subscriber::receive"))? else {
            return Ok(None);
        };
        let got_len = sample.payload().len();
        if got_len != self.spec.slice_len() {
            return Err(IpcError::PayloadLength {
                service: self.name.clone(),
                expected: self.spec.slice_len(),
                got: got_len,
            });
        }
        let seq = sample.user_header().sequence;
        if seq != self.expected_sequence {
            let expected = self.expected_sequence;
            self.expected_sequence = seq.wrapping_add(1);
            return Err(IpcError::SequenceGap { service: self.name.clone(), expected, got: seq });
        }
        self.expected_sequence += 1;
        Ok(Some(Block { sample, channels: self.spec.channels }))
    }

    /// Waits for the next block until `deadline`; `Ok(None)` means the deadline passed with no
    /// block (then [`RunIpc::dead_peers`] tells a dead peer from a slow one).
    ///
    /// [`WaitMode::Spin`] busy-polls for at most the spin budget
    /// ([`BlockSubscriber::set_realtime`]), then blocks on the event; a real-time receiver whose
    /// CPU share is too high skips the spin. [`WaitMode::Event`] sleeps on a WaitSet with a
    /// deadline attachment of the service's event listener. Errors as
    /// [`BlockSubscriber::try_receive`], plus [`IpcError::Interrupted`] in event mode when signal
    /// handling is enabled.
    pub fn receive(&mut self, wait: WaitMode, deadline: Instant) -> Result<Option<Block>> {
        match wait {
            WaitMode::Spin => {
                if let Some(duty) = &mut self.duty {
                    if !duty.may_spin(monotonic_ns()) {
                        return self.receive(WaitMode::Event, deadline);
                    }
                }
                let mut polls: u32 = 0;
                let spin_until = Instant::now() + self.spin_budget;
                loop {
                    if let Some(block) = self.try_receive()? {
                        return Ok(Some(block));
                    }
                    polls = polls.saturating_add(1);
                    if polls & 63 == 0 {
                        let now = Instant::now();
                        if now >= deadline {
                            return Ok(None);
                        }
                        // A peer that stays silent for the whole budget is computing (e.g. the
                        // estimator's correction between cycles): block on the event instead
                        // of burning a core it may need.
                        if now >= spin_until {
                            return self.receive(WaitMode::Event, deadline);
                        }
                        // After a short pure spin, yield between polls: on a loaded machine
                        // (2 cores, other work) this lets the peer we wait for run on our core
                        // instead of losing a whole time slice to us; when the machine is idle
                        // sched_yield returns at once, so latency stays that of a spin.
                        if polls >= SPIN_BEFORE_YIELD {
                            std::thread::yield_now();
                        }
                    }
                    std::hint::spin_loop();
                }
            }
            WaitMode::Event => {
                loop {
                    // check the queue first: a notification raised before we started to wait
                    // is still pending on the listener, so no wake-up is lost
                    if let Some(block) = self.try_receive()? {
                        return Ok(Some(block));
                    }
                    let now = Instant::now();
                    if now >= deadline {
                        return Ok(None);
                    }
                    self.wait_event(deadline - now)?;
                }
            }
        }
    }

    /// Sleeps until the listener is notified or `timeout` passes, then drains the listener.
    fn wait_event(&self, timeout: Duration) -> Result<()> {
        let (listener, waitset) = (&self.listener, &self.waitset);
        let result = {
            let _guard = waitset.attach_deadline(listener, timeout).map_err(ice("WaitSet::attach_deadline"))?;
            waitset
                .wait_and_process_once_with_timeout(|_| CallbackProgression::Stop, timeout)
                .map_err(ice("WaitSet::wait_and_process_once_with_timeout"))?
        };
        match result {
            WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt => {
                Err(IpcError::Interrupted { service: self.name.clone() })
            }
            _ => {
                listener.try_wait(|_| {}).map_err(ice("Listener::try_wait"))?;
                Ok(())
            }
        }
    }
}

/// Blocks (never spins) until any of `subscribers` is notified of a new block or `timeout`
/// passes; then drains their listeners. The caller then calls
/// [`BlockSubscriber::try_receive`] on each. Used by the recorder, which waits on several
/// services at once; allocates a little per call, so it is not meant for a per-block hot path.
///
/// Errors with [`IpcError::Interrupted`] when iceoryx2 signal handling is enabled and a
/// termination signal arrives.
pub fn wait_any(subscribers: &[&BlockSubscriber], timeout: Duration) -> Result<()> {
    let signal_mode = subscribers.first().map(|s| s.signal_mode).unwrap_or(SignalHandlingMode::Disabled);
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(signal_mode)
        .create::<ipc::Service>()
        .map_err(ice("WaitSetBuilder::create"))?;
    let listeners: Vec<&Listener<ipc::Service>> = subscribers.iter().map(|s| &s.listener).collect();
    let mut guards = Vec::with_capacity(listeners.len());
    for l in &listeners {
        guards.push(waitset.attach_notification(*l).map_err(ice("WaitSet::attach_notification"))?);
    }
    let result = waitset
        .wait_and_process_once_with_timeout(|_| CallbackProgression::Stop, timeout)
        .map_err(ice("WaitSet::wait_and_process_once_with_timeout"))?;
    drop(guards);
    for l in &listeners {
        l.try_wait(|_| {}).map_err(ice("Listener::try_wait"))?;
    }
    match result {
        WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt => {
            Err(IpcError::Interrupted { service: subscribers.first().map(|s| s.name.clone()).unwrap_or_default() })
        }
        _ => Ok(()),
    }
}
