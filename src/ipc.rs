//! iceoryx2 ports for both sides of the link: [`ControllerPorts`] for the
//! controller, [`RobotPorts`] for whatever supplies the robot (the
//! simulator, a hardware bridge, the stand-in robot of the tests).
//!
//! Both sides open every service with the same settings through
//! [`open_pubsub`] / [`open_event`], with iceoryx2's built-in default
//! configuration (not a config file looked up relative to the working
//! directory), so two processes always agree. A peer built with another
//! payload layout fails here with [`IpcError::Open`], naming the service,
//! the type this build expects and its size.

use core::fmt::Debug;
use core::time::Duration;

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use crate::messages::{JointCmdMsg, ObjectsMsg, RobotStateMsg, ServiceNames, TelemetryMsg, TeleopMsg};

/// The iceoryx2 service flavour: inter-process, single-threaded ports.
pub type Svc = ipc::Service;

/// What went wrong opening or using the link.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// Creating the iceoryx2 node failed.
    #[error("cannot create iceoryx2 node: {0}")]
    Node(String),
    /// A service name is invalid.
    #[error("invalid service name {name:?}: {reason}")]
    Name {
        /// The name.
        name: String,
        /// Why.
        reason: String,
    },
    /// Opening a service or port failed (e.g. the peer uses another layout).
    #[error("cannot open {service:?} for {type_name} ({size} bytes): {reason}{hint}")]
    Open {
        /// Service name.
        service: String,
        /// The payload's iceoryx2 type name this build uses (versioned, e.g.
        /// `scoop_toss::RobotStateMsg/v1`: the name both sides must give).
        type_name: &'static str,
        /// Its size.
        size: usize,
        /// iceoryx2's error.
        reason: String,
        /// What that error usually means here (may be empty).
        hint: String,
    },
    /// Sending or receiving failed.
    #[error("{0}")]
    Transfer(String),
}

/// Creates a node with the built-in default configuration.
pub fn node(name: &str) -> Result<Node<Svc>, IpcError> {
    let name = NodeName::new(name).map_err(|e| IpcError::Node(format!("{e:?}")))?;
    NodeBuilder::new()
        .name(&name)
        .config(&iceoryx2::config::Config::default())
        // Our loops watch SIGINT/SIGTERM themselves (signal-hook flags).
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Svc>()
        .map_err(|e| IpcError::Node(format!("{e:?}")))
}

fn service_name(name: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(name).map_err(|e| IpcError::Name { name: name.into(), reason: format!("{e:?}") })
}

/// The service settings every peer must use (README, "Pairing a robot
/// side"): publish-subscribe services keep the newest sample for a late
/// subscriber and drop the oldest when a subscriber falls behind.
pub mod settings {
    /// Samples a new subscriber gets from before it subscribed.
    pub const HISTORY_SIZE: usize = 1;
    /// Samples a subscriber's buffer holds (the oldest dropped when full).
    pub const SUBSCRIBER_BUFFER: usize = 4;
    /// Publishers per publish-subscribe service.
    pub const MAX_PUBLISHERS: usize = 4;
    /// Subscribers per publish-subscribe service.
    pub const MAX_SUBSCRIBERS: usize = 8;
    /// Nodes per service (both kinds).
    pub const MAX_NODES: usize = 16;
    /// The largest event id of the event services (one id: 0).
    pub const EVENT_ID_MAX: usize = 1;
    /// Notifiers per event service.
    pub const MAX_NOTIFIERS: usize = 4;
    /// Listeners per event service.
    pub const MAX_LISTENERS: usize = 4;
}

/// The iceoryx2 type name of a payload (versioned, e.g.
/// `scoop_toss::RobotStateMsg/v1`): the name a peer's payload must carry.
pub fn type_name<T: ZeroCopySend>() -> &'static str {
    // SAFETY: `type_name` only reads the name the derive attribute gave.
    unsafe { <T as ZeroCopySend>::type_name() }
}

fn open_err<T: ZeroCopySend>(service: &str, e: impl Debug) -> IpcError {
    use settings::*;
    let reason = format!("{e:?}");
    let hint = if reason.contains("IncompatibleTypes") {
        " (the peer's payload has another type name or layout: both sides must use the versioned type name above)"
            .to_string()
    } else if reason.contains("DoesNotSupport") || reason.contains("IncompatibleOverflow") {
        format!(
            " (the service exists with other settings, e.g. created by a peer with iceoryx2's defaults: every peer \
             must use history {HISTORY_SIZE}, subscriber buffer {SUBSCRIBER_BUFFER}, safe overflow on, at most \
             {MAX_PUBLISHERS} publishers, {MAX_SUBSCRIBERS} subscribers and {MAX_NODES} nodes; event services event \
             id max {EVENT_ID_MAX}, {MAX_NOTIFIERS} notifiers, {MAX_LISTENERS} listeners)"
        )
    } else {
        String::new()
    };
    IpcError::Open {
        service: service.into(),
        type_name: type_name::<T>(),
        size: core::mem::size_of::<T>(),
        reason,
        hint,
    }
}

/// Opens (or creates) a publish-subscribe service with this project's
/// settings: a subscriber sees the newest samples (history 1, small buffer,
/// the oldest dropped when full), up to 4 publishers and 8 subscribers.
pub fn open_pubsub<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<Svc>,
    name: &str,
) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, T, ()>, IpcError> {
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<T>()
        .history_size(settings::HISTORY_SIZE)
        .subscriber_max_buffer_size(settings::SUBSCRIBER_BUFFER)
        .enable_safe_overflow(true)
        .max_publishers(settings::MAX_PUBLISHERS)
        .max_subscribers(settings::MAX_SUBSCRIBERS)
        .max_nodes(settings::MAX_NODES)
        .open_or_create()
        .map_err(|e| open_err::<T>(name, e))
}

/// Opens (or creates) an event service with one event id (the listener
/// then scans a one-bit set, ~5 us cheaper per wake than the default 255).
pub fn open_event(
    node: &Node<Svc>,
    name: &str,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<Svc>, IpcError> {
    node.service_builder(&service_name(name)?)
        .event()
        .event_id_max_value(settings::EVENT_ID_MAX)
        .max_notifiers(settings::MAX_NOTIFIERS)
        .max_listeners(settings::MAX_LISTENERS)
        .max_nodes(settings::MAX_NODES)
        .open_or_create()
        .map_err(|e| open_err::<u8>(name, e))
}

fn publisher<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<Svc>,
    name: &str,
) -> Result<Publisher<Svc, T, ()>, IpcError> {
    open_pubsub::<T>(node, name)?.publisher_builder().create().map_err(|e| open_err::<T>(name, e))
}

fn subscriber<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<Svc>,
    name: &str,
) -> Result<Subscriber<Svc, T, ()>, IpcError> {
    open_pubsub::<T>(node, name)?.subscriber_builder().create().map_err(|e| open_err::<T>(name, e))
}

/// Publishes one sample by value (zero-copy loan, write, send).
pub fn publish<T: Debug + ZeroCopySend + Copy>(p: &Publisher<Svc, T, ()>, value: T) -> Result<(), IpcError> {
    let s = p.loan_uninit().map_err(|e| IpcError::Transfer(format!("loan: {e:?}")))?;
    s.write_payload(value).send().map_err(|e| IpcError::Transfer(format!("send: {e:?}")))?;
    Ok(())
}

/// Drains a subscriber, keeping the newest sample. Returns whether one came.
pub fn receive_newest<T: Debug + ZeroCopySend + Copy>(
    s: &Subscriber<Svc, T, ()>,
    newest: &mut T,
) -> Result<bool, IpcError> {
    let mut got = false;
    while let Some(sample) = s.receive().map_err(|e| IpcError::Transfer(format!("receive: {e:?}")))? {
        *newest = *sample;
        got = true;
    }
    Ok(got)
}

fn listener(node: &Node<Svc>, name: &str) -> Result<Listener<Svc>, IpcError> {
    open_event(node, name)?.listener_builder().create().map_err(|e| open_err::<u8>(name, e))
}

fn notifier(node: &Node<Svc>, name: &str) -> Result<Notifier<Svc>, IpcError> {
    open_event(node, name)?.notifier_builder().create().map_err(|e| open_err::<u8>(name, e))
}

/// Waits on `l` for at most `timeout`; true if woken by an event.
pub fn wait_event(l: &Listener<Svc>, timeout: Duration) -> Result<bool, IpcError> {
    match l.timed_wait(|_| (), timeout) {
        Ok(n) => Ok(n > 0),
        // A signal (SIGTERM, SIGINT) cut the wait short: the caller's stop
        // flag decides what happens next.
        Err(ListenerWaitError::InterruptSignal) => Ok(false),
        Err(e) => Err(IpcError::Transfer(format!("wait: {e:?}"))),
    }
}

/// The controller's end of the link.
pub struct ControllerPorts {
    /// The node (kept alive with the ports).
    pub node: Node<Svc>,
    /// `robot/state`.
    pub state: Subscriber<Svc, RobotStateMsg, ()>,
    /// `robot/objects`.
    pub objects: Subscriber<Svc, ObjectsMsg, ()>,
    /// `robot/teleop`.
    pub teleop: Subscriber<Svc, TeleopMsg, ()>,
    /// `robot/joint_cmd`.
    pub joint_cmd: Publisher<Svc, JointCmdMsg, ()>,
    /// `robot/telemetry`.
    pub telemetry: Publisher<Svc, TelemetryMsg, ()>,
    /// Woken when the robot side publishes a state (event-wake mode).
    pub state_ready: Listener<Svc>,
    /// Notified after each command.
    pub cmd_ready: Notifier<Svc>,
}

impl ControllerPorts {
    /// Opens every port under `names`.
    pub fn open(node_name: &str, names: &ServiceNames) -> Result<Self, IpcError> {
        let node = node(node_name)?;
        Ok(Self {
            state: subscriber(&node, &names.state)?,
            objects: subscriber(&node, &names.objects)?,
            teleop: subscriber(&node, &names.teleop)?,
            joint_cmd: publisher(&node, &names.joint_cmd)?,
            telemetry: publisher(&node, &names.telemetry)?,
            state_ready: listener(&node, &names.state_event)?,
            cmd_ready: notifier(&node, &names.cmd_event)?,
            node,
        })
    }
}

/// The robot's end of the link (simulator, hardware bridge, stand-in).
pub struct RobotPorts {
    /// The node (kept alive with the ports).
    pub node: Node<Svc>,
    /// `robot/state`.
    pub state: Publisher<Svc, RobotStateMsg, ()>,
    /// `robot/objects`.
    pub objects: Publisher<Svc, ObjectsMsg, ()>,
    /// `robot/joint_cmd`.
    pub joint_cmd: Subscriber<Svc, JointCmdMsg, ()>,
    /// Notified after each state.
    pub state_ready: Notifier<Svc>,
    /// Woken when the controller publishes a command.
    pub cmd_ready: Listener<Svc>,
}

impl RobotPorts {
    /// Opens every port under `names`.
    pub fn open(node_name: &str, names: &ServiceNames) -> Result<Self, IpcError> {
        let node = node(node_name)?;
        Ok(Self {
            state: publisher(&node, &names.state)?,
            objects: publisher(&node, &names.objects)?,
            joint_cmd: subscriber(&node, &names.joint_cmd)?,
            state_ready: notifier(&node, &names.state_event)?,
            cmd_ready: listener(&node, &names.cmd_event)?,
            node,
        })
    }

    /// Publishes a state and wakes an event-waiting controller.
    pub fn publish_state(&self, s: RobotStateMsg) -> Result<(), IpcError> {
        publish(&self.state, s)?;
        self.state_ready.notify().map_err(|e| IpcError::Transfer(format!("notify: {e:?}")))?;
        Ok(())
    }
}

/// A teleop publisher (joystick bridge, tests).
pub struct TeleopPort {
    /// The node.
    pub node: Node<Svc>,
    /// `robot/teleop`.
    pub teleop: Publisher<Svc, TeleopMsg, ()>,
}

impl TeleopPort {
    /// Opens the teleop publisher under `names`.
    pub fn open(node_name: &str, names: &ServiceNames) -> Result<Self, IpcError> {
        let node = node(node_name)?;
        Ok(Self { teleop: publisher(&node, &names.teleop)?, node })
    }
}

/// Removes the iceoryx2 resources of dead nodes (a crashed peer). Costs
/// ~0.3-0.8 ms: call it at start-up, never in the loop.
pub fn cleanup_dead_nodes() {
    let _ = Node::<Svc>::list(&iceoryx2::config::Config::default(), |state| {
        if let NodeState::Dead(dead) = state {
            let _ = dead.try_remove_stale_resources();
        }
        CallbackProgression::Continue
    });
}
