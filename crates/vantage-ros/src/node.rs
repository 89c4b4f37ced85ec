//! [`NodeHandle`]: a ros2-client node with the Vantage conventions applied.

use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use ros2_client::action::{ActionClientQosPolicies, ActionServerQosPolicies};
use ros2_client::rosout::{NodeLoggingHandle, RosoutRaw};
use ros2_client::{
    ActionClient, ActionServer, ActionTypeName, Client, Context, Message, MessageTypeName, Name,
    Node, NodeName, NodeOptions, Publisher, QosProfile, Server, ServiceMapping, ServiceTypeName,
    Subscription,
};
use tokio::sync::watch;
use vantage_msgs::{RosAction, RosService, RosType};

use crate::args::{LogLevel, Remap, RosArgs};
use crate::context::DdsSettings;
use crate::names::resolve_remapped;
use crate::param_server::ParamServer;
use crate::param_services::ParamServices;
use crate::params::load_tree;
use crate::schema::ServedParams;
use crate::{RosError, qos};

/// The ros2-client server of action `A` ([`NodeHandle::action_server`]).
pub type ActionServerOf<A> =
    ActionServer<<A as RosAction>::Goal, <A as RosAction>::Result, <A as RosAction>::Feedback>;

/// The ros2-client client of action `A` ([`NodeHandle::action_client`]).
pub type ActionClientOf<A> =
    ActionClient<<A as RosAction>::Goal, <A as RosAction>::Result, <A as RosAction>::Feedback>;

/// A logger writing to stderr and `/rosout` under the node's name. Cheap to clone and
/// `Send`, for tasks.
#[derive(Clone)]
pub struct Logger {
    name: Arc<str>,
    rosout: Arc<NodeLoggingHandle>,
    min: LogLevel,
}

impl Logger {
    /// Logs `msg` at `level` (dropped, unformatted, below the `--log-level` threshold,
    /// default INFO). The [`info!`](crate::info) family of macros calls this with
    /// `format_args!`.
    pub fn log(&self, level: LogLevel, msg: impl std::fmt::Display) {
        if level < self.min {
            return;
        }
        let msg = msg.to_string();
        let stamp = ros2_client::builtin_interfaces::Time::now();
        let nanos = stamp.to_nanos();
        eprintln!(
            "[{}] [{}.{:09}] [{}]: {msg}",
            level.name(),
            nanos.div_euclid(1_000_000_000),
            nanos.rem_euclid(1_000_000_000),
            self.name
        );
        let rl = match level {
            LogLevel::Debug => ros2_client::ros2::LogLevel::Debug,
            LogLevel::Info => ros2_client::ros2::LogLevel::Info,
            LogLevel::Warn => ros2_client::ros2::LogLevel::Warn,
            LogLevel::Error => ros2_client::ros2::LogLevel::Error,
            LogLevel::Fatal => ros2_client::ros2::LogLevel::Fatal,
        };
        self.rosout
            .rosout_raw(stamp, rl, &self.name, &msg, "", "", 0);
    }

    /// Logs at DEBUG.
    pub fn debug(&self, msg: &str) {
        self.log(LogLevel::Debug, msg);
    }
    /// Logs at INFO.
    pub fn info(&self, msg: &str) {
        self.log(LogLevel::Info, msg);
    }
    /// Logs at WARN.
    pub fn warn(&self, msg: &str) {
        self.log(LogLevel::Warn, msg);
    }
    /// Logs at ERROR.
    pub fn error(&self, msg: &str) {
        self.log(LogLevel::Error, msg);
    }
}

/// A running ROS 2 node: name and namespace from the command line, typed parameters
/// served through the standard parameter services (as rclcpp's: see
/// [`crate::param_server`]), `/rosout` logging, remapped names and the project's QoS
/// presets.
///
/// Must be created inside a tokio runtime: the node's spinner (discovery, parameter
/// services) runs as a tokio task until the handle is dropped.
pub struct NodeHandle<P: ServedParams> {
    node: Node,
    name: String,
    namespace: String,
    remaps: Vec<Remap>,
    params: Arc<Mutex<ParamServer<P>>>,
    rx: watch::Receiver<P>,
    logger: Logger,
    /// Serves the parameter services; stopped with the handle.
    param_task: tokio::task::AbortHandle,
}

impl<P: ServedParams> Drop for NodeHandle<P> {
    fn drop(&mut self) {
        self.param_task.abort();
    }
}

pub(crate) fn dds<E: std::error::Error + Send + Sync + 'static>(
    what: &'static str,
) -> impl Fn(E) -> RosError {
    move |e| RosError::Dds {
        what,
        source: Box::new(e),
    }
}

fn split_type(type_name: &'static str) -> (&'static str, &'static str) {
    let package = type_name.split('/').next().unwrap_or_default();
    let name = type_name.rsplit('/').next().unwrap_or_default();
    (package, name)
}

impl<P: ServedParams> NodeHandle<P> {
    /// Creates the node `default_name` (subject to `-r __node:=` / `__ns:=`) on a context
    /// built from the environment ([`DdsSettings::from_env`]).
    pub fn new(default_name: &str, args: &RosArgs) -> Result<Self, RosError> {
        let (settings, warnings) = DdsSettings::from_env()?;
        let ctx = settings.context()?;
        let handle = Self::with_context(&ctx, default_name, args)?;
        for w in warnings {
            crate::warn!(handle.logger, "{w}");
        }
        Ok(handle)
    }

    /// Creates the node on an existing context (tests use one with a private domain id).
    pub fn with_context(
        ctx: &Context,
        default_name: &str,
        args: &RosArgs,
    ) -> Result<Self, RosError> {
        let runtime = tokio::runtime::Handle::try_current().map_err(|_| RosError::NoRuntime)?;
        let name = args.resolved_node_name(default_name);
        let namespace = args.resolved_namespace(default_name);
        let (typed, tree) = load_tree::<P>(&name, &namespace, args)?;
        let (tx, rx) = watch::channel(typed.clone());
        // The parameter services are ours (ParamServices), not ros2-client's: its
        // validate-each-alone store cannot check a candidate as a whole.
        let options = NodeOptions::new()
            .enable_rosout(true)
            .start_parameter_services(false);
        let node_name = NodeName::new(&namespace, &name).map_err(|e| {
            RosError::Name(crate::NameError {
                name: format!("{namespace}/{name}"),
                reason: name_reason(&e),
            })
        })?;
        let mut node = ctx
            .new_node(node_name, options)
            .map_err(dds("create node"))?;
        let fqn = node.fully_qualified_name();
        let params = Arc::new(Mutex::new(ParamServer::new(&fqn, typed, tree)?));
        let services = ParamServices::new(&mut node, ctx, &fqn)?;
        crate::announce::spawn(ctx, &runtime)?;
        let spinner = node.spinner().map_err(dds("create spinner"))?;
        runtime.spawn(async move {
            if let Err(e) = spinner.spin().await {
                eprintln!("[ERROR] node spinner stopped: {e}");
            }
        });
        let logger_name = namespace
            .trim_start_matches('/')
            .split('/')
            .filter(|s| !s.is_empty())
            .chain([name.as_str()])
            .collect::<Vec<_>>()
            .join(".");
        let logger = Logger {
            name: logger_name.into(),
            rosout: Arc::new(node.logging_handle()),
            min: args.log_level.unwrap_or(LogLevel::Info),
        };
        for w in &args.warnings {
            logger.warn(w);
        }
        let param_task = runtime
            .spawn(services.serve(Arc::clone(&params), tx, logger.clone()))
            .abort_handle();
        // Samples the transport drops for their size never reach the node's code: say so
        // in the node's log, once a second at most.
        let watch_log = logger.clone();
        runtime.spawn(async move {
            let mut seen = crate::context::oversize_samples_dropped();
            let mut tick = tokio::time::interval(std::time::Duration::from_secs(1));
            loop {
                tick.tick().await;
                let now = crate::context::oversize_samples_dropped();
                if now > seen {
                    crate::error!(
                        watch_log,
                        "DDS dropped {} incoming sample(s) larger than the size limit (max_points)",
                        now - seen
                    );
                    seen = now;
                }
            }
        });
        Ok(NodeHandle {
            node,
            name,
            namespace,
            remaps: args.remaps.clone(),
            params,
            rx,
            logger,
            param_task,
        })
    }

    /// The node's base name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The node's namespace (absolute).
    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    /// The current typed parameters (updated by the parameter services).
    pub fn params(&self) -> P {
        self.rx.borrow().clone()
    }

    /// A receiver that sees every parameter change.
    pub fn params_watch(&self) -> watch::Receiver<P> {
        self.rx.clone()
    }

    /// The parameter changes made from now on through the parameter services
    /// (`ros2 param set`), for a node's event loop.
    pub fn param_updates(&self) -> ParamUpdates<P> {
        let mut rx = self.rx.clone();
        rx.borrow_and_update(); // the current values are not an update
        ParamUpdates { rx }
    }

    /// The parameter tree as YAML (for logging the effective configuration).
    pub fn params_yaml(&self) -> String {
        let state = self.params.lock().unwrap_or_else(PoisonError::into_inner);
        serde_yaml::to_string(state.tree()).unwrap_or_default()
    }

    /// The node's logger.
    pub fn logger(&self) -> Logger {
        self.logger.clone()
    }

    /// The underlying ros2-client node.
    pub fn node(&self) -> &Node {
        &self.node
    }

    /// The underlying ros2-client node, mutably (to create entities directly).
    pub fn node_mut(&mut self) -> &mut Node {
        &mut self.node
    }

    /// Resolves a topic or service name (`~/x`, relative, absolute) and applies `-r`.
    pub fn resolve(&self, name: &str) -> Result<String, RosError> {
        Ok(resolve_remapped(
            name,
            &self.namespace,
            &self.name,
            &self.remaps,
        )?)
    }

    fn ros_name(&self, name: &str) -> Result<Name, RosError> {
        let resolved = self.resolve(name)?;
        Name::parse(&resolved).map_err(|e| {
            RosError::Name(crate::NameError {
                name: resolved,
                reason: name_reason(&e),
            })
        })
    }

    /// A publisher of `M` on `topic` with `qos` (use the [`qos`] presets).
    pub fn publisher<M: RosType + Message>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<Publisher<M>, RosError> {
        let name = self.ros_name(topic)?;
        let (package, type_name) = split_type(M::TYPE_NAME);
        let topic = self
            .node
            .create_topic(&name, MessageTypeName::new(package, type_name), &qos)
            .map_err(dds("create topic"))?;
        self.node
            .create_publisher(&topic, Some(qos))
            .map_err(dds("create publisher"))
    }

    /// A subscription to `M` on `topic` with `qos`.
    pub fn subscription<M: RosType + Message>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<Subscription<M>, RosError> {
        let name = self.ros_name(topic)?;
        let (package, type_name) = split_type(M::TYPE_NAME);
        let topic = self
            .node
            .create_topic(&name, MessageTypeName::new(package, type_name), &qos)
            .map_err(dds("create topic"))?;
        self.node
            .create_subscription(&topic, Some(qos))
            .map_err(dds("create subscription"))
    }

    /// A server of service `S` on `name`, with the Enhanced mapping rclcpp/rclpy on Fast
    /// DDS use, and [`qos::services`].
    pub fn server<S: RosService>(
        &mut self,
        name: &str,
    ) -> Result<Server<S::Request, S::Response>, RosError>
    where
        S::Request: Message,
        S::Response: Message,
    {
        let name = self.ros_name(name)?;
        let (package, type_name) = split_type(S::TYPE_NAME);
        self.node
            .create_server(
                ServiceMapping::Enhanced,
                &name,
                &ServiceTypeName::new(package, type_name),
                qos::services(),
                qos::services(),
            )
            .map_err(dds("create service server"))
    }

    /// A client of service `S` on `name` (Enhanced mapping, [`qos::services`] requests,
    /// replies read with [`qos::service_replies`]).
    pub fn client<S: RosService>(
        &mut self,
        name: &str,
    ) -> Result<Client<S::Request, S::Response>, RosError>
    where
        S::Request: Message,
        S::Response: Message,
    {
        let name = self.ros_name(name)?;
        let (package, type_name) = split_type(S::TYPE_NAME);
        self.node
            .create_client(
                ServiceMapping::Enhanced,
                &name,
                &ServiceTypeName::new(package, type_name),
                qos::services(),
                qos::service_replies(),
            )
            .map_err(dds("create service client"))
    }

    /// A server of action `A` on `name` (its `_action/send_goal`, `cancel_goal` and
    /// `get_result` services with the Enhanced mapping and [`qos::services`], `feedback`
    /// with [`qos::default`], `status` with [`qos::action_status`]: rcl_action's
    /// defaults). Wrap it in `ros2_client::AsyncActionServer` to serve it.
    pub fn action_server<A: RosAction>(&mut self, name: &str) -> Result<ActionServerOf<A>, RosError>
    where
        A::Goal: Message,
        A::Result: Message,
        A::Feedback: Message,
    {
        let name = self.ros_name(name)?;
        let qos = ActionServerQosPolicies {
            goal_service: qos::services(),
            result_service: qos::services(),
            cancel_service: qos::services(),
            feedback_publisher: qos::default(),
            status_publisher: qos::action_status(),
        };
        self.node
            .create_action_server(
                ServiceMapping::Enhanced,
                &name,
                &ActionTypeName::new(A::package(), A::type_name()),
                qos,
            )
            .map_err(dds("create action server"))
    }

    /// A client of action `A` on `name`, with the QoS of [`NodeHandle::action_server`]
    /// except its three services, [`qos::service_replies`]: their replies to every client
    /// reach every client's reader, as a service client's do (ros2-client takes one QoS
    /// per service, so the goal, cancel and result requests keep as many; they are few).
    pub fn action_client<A: RosAction>(&mut self, name: &str) -> Result<ActionClientOf<A>, RosError>
    where
        A::Goal: Message,
        A::Result: Message,
        A::Feedback: Message,
    {
        let name = self.ros_name(name)?;
        let qos = ActionClientQosPolicies {
            goal_service: qos::service_replies(),
            result_service: qos::service_replies(),
            cancel_service: qos::service_replies(),
            feedback_subscription: qos::default(),
            status_subscription: qos::action_status(),
        };
        self.node
            .create_action_client(
                ServiceMapping::Enhanced,
                &name,
                &ActionTypeName::new(A::package(), A::type_name()),
                qos,
            )
            .map_err(dds("create action client"))
    }

    /// Waits (up to `timeout`) for the server of `client`, sends `request` and waits for
    /// the response in the same overall `timeout`.
    pub async fn call<Req, Resp>(
        &self,
        client: &Client<Req, Resp>,
        request: Req,
        timeout: Duration,
    ) -> Result<Resp, RosError>
    where
        Req: Message + Clone + 'static,
        Resp: Message + 'static,
    {
        let call = async {
            client.wait_for_service(&self.node).await;
            client
                .async_call_service(request)
                .await
                .map_err(|source| RosError::Service { source })
        };
        tokio::time::timeout(timeout, call)
            .await
            .map_err(|_| RosError::Timeout {
                what: "service call",
                after: timeout,
            })?
    }

    /// [`NodeHandle::call`] for an idempotent service (a reset, `/synthesize_grasp`,
    /// `get_parameters`), re-sending the request after 1 s, 2 s, 4 s, ... until `timeout`
    /// in all. A request sent just after the client or the server came up can be lost
    /// (the server has not matched this client yet, or a dead server's entry keeps
    /// `wait_for_service` satisfied until its lease ends; docs/ROBUSTNESS.md), and a
    /// re-sent one gets through. Attempts grow, so a slow answer is still awaited.
    pub async fn call_idempotent<Req, Resp>(
        &self,
        client: &Client<Req, Resp>,
        request: Req,
        timeout: Duration,
    ) -> Result<Resp, RosError>
    where
        Req: Message + Clone + 'static,
        Resp: Message + 'static,
    {
        let deadline = tokio::time::Instant::now() + timeout;
        let mut attempt = Duration::from_secs(1);
        loop {
            let left = deadline.saturating_duration_since(tokio::time::Instant::now());
            let this = attempt.min(left);
            match self.call(client, request.clone(), this).await {
                Err(RosError::Timeout { .. }) if this < left => attempt *= 2,
                Err(RosError::Timeout { what, .. }) => {
                    return Err(RosError::Timeout {
                        what,
                        after: timeout,
                    });
                }
                other => return other,
            }
        }
    }
}

pub(crate) fn name_reason(e: &ros2_client::names::NameError) -> &'static str {
    match e {
        ros2_client::names::NameError::Empty => "empty name",
        ros2_client::names::NameError::BadChar(_) => "bad character",
        ros2_client::names::NameError::BadSlash(..) => "misplaced `/`",
    }
}

/// Parameter changes of a node, see [`NodeHandle::param_updates`].
#[derive(Debug)]
pub struct ParamUpdates<P> {
    rx: watch::Receiver<P>,
}

impl<P: Clone> ParamUpdates<P> {
    /// The next changed parameters. Pends forever once the parameter server is gone,
    /// so a `select!` branch on it never spins.
    pub async fn changed(&mut self) -> P {
        if self.rx.changed().await.is_err() {
            std::future::pending::<()>().await;
        }
        self.rx.borrow_and_update().clone()
    }
}
