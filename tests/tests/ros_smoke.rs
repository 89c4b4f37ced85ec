//! Two nodes in one process on a private ROS domain: a PointCloud2 through the topic
//! helpers, a Trigger service call, and parameters through the parameter services.
//!
//! Each test uses its own context per node (two DDS participants, as two processes
//! would) on its own domain id, so tests do not see each other or other ROS systems.

use std::time::Duration;

use serde::{Deserialize, Serialize};
use vantage_core::Point;
use vantage_msgs::sensor_msgs::PointCloud2;
use vantage_msgs::std_msgs::Header;
use vantage_msgs::std_srvs::{Trigger, TriggerRequest, TriggerResponse};
use vantage_msgs::{DecodedCloud, encode_xyz};
use vantage_ros::ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse,
    SetParametersRequest, SetParametersResponse,
};
use vantage_ros::ros2_client::{Name, Parameter, ParameterValue, ServiceMapping, ServiceTypeName};
use vantage_ros::{DdsSettings, DiscoveryRange, NoParams, NodeHandle, RosArgs, qos};

const TIMEOUT: Duration = Duration::from_secs(30);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pointcloud_and_trigger_between_two_nodes() {
    let s = DdsSettings::new(41, DiscoveryRange::Subnet);
    let args = RosArgs::default();
    let mut a =
        NodeHandle::<NoParams>::with_context(&s.context().unwrap(), "smoke_a", &args).unwrap();
    let mut b =
        NodeHandle::<NoParams>::with_context(&s.context().unwrap(), "smoke_b", &args).unwrap();

    let pts = [
        Point::new(0.1, 0.2, 0.3),
        Point::new(f32::NAN, 0.0, 0.0),
        Point::new(1.0, -1.0, 2.0),
        Point::new(0.0, 0.0, 1.0),
    ];
    let sent = encode_xyz(
        Header::new(Default::default(), "camera_depth_optical_frame"),
        &pts,
        2,
        2,
    )
    .unwrap();
    let publisher = a
        .publisher::<PointCloud2>("/camera/depth/points", qos::sensor_data())
        .unwrap();
    let subscription = b
        .subscription::<PointCloud2>("camera/depth/points", qos::sensor_data())
        .unwrap();
    // Best effort: publish until the subscriber has one.
    let msg = sent.clone();
    let pub_task = tokio::spawn(async move {
        loop {
            publisher.publish(msg.clone()).expect("publish");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    });
    let (got, _info) = tokio::time::timeout(TIMEOUT, subscription.async_take())
        .await
        .expect("cloud in time")
        .expect("cloud");
    pub_task.abort();
    assert_eq!(got, sent);
    let decoded = DecodedCloud::try_from(&got).unwrap();
    assert_eq!((decoded.cloud.len(), decoded.dropped_non_finite), (3, 1));

    let server = a.server::<Trigger>("~/reset").unwrap();
    let srv_task = tokio::spawn(async move {
        loop {
            let Ok((id, _req)) = server.async_receive_request().await else {
                continue;
            };
            let resp = TriggerResponse {
                success: true,
                message: "reset done".into(),
            };
            let _ = server.async_send_response(id, resp).await;
        }
    });
    let client = b.client::<Trigger>("/smoke_a/reset").unwrap();
    // Right after both came up: the first request can be lost (docs/ROBUSTNESS.md);
    // this Trigger is idempotent, so it is re-sent (CI: a single call timed out once).
    let resp = b
        .call_idempotent(&client, TriggerRequest::default(), TIMEOUT)
        .await
        .expect("trigger answered");
    srv_task.abort();
    assert_eq!(
        resp,
        TriggerResponse {
            success: true,
            message: "reset done".into()
        }
    );
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Params {
    rate_hz: f64,
    grasp: GraspParams,
}
impl Default for Params {
    fn default() -> Self {
        Params {
            rate_hz: 10.0,
            grasp: GraspParams {
                opening: 0.08,
                attempts: 3,
            },
        }
    }
}
impl vantage_ros::ServedParams for Params {
    fn schema() -> vantage_ros::Schema {
        vantage_ros::Schema::default()
    }
    fn check(&self) -> Result<(), vantage_ros::BadParam> {
        Ok(())
    }
}
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct GraspParams {
    opening: f64,
    attempts: u32,
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn parameters_set_through_the_service_are_visible() {
    let s = DdsSettings::new(42, DiscoveryRange::Localhost);
    let argv = ["--ros-args", "-p", "rate_hz:=5.0"].map(String::from);
    let (_, args) = RosArgs::parse(argv).unwrap();
    let node =
        NodeHandle::<Params>::with_context(&s.context().unwrap(), "param_node", &args).unwrap();
    assert_eq!(node.params().rate_hz, 5.0);
    let mut watch = node.params_watch();
    let mut tool = NodeHandle::<NoParams>::with_context(
        &s.context().unwrap(),
        "param_tool",
        &RosArgs::default(),
    )
    .unwrap();

    let sq = qos::services();
    let set = tool
        .node_mut()
        .create_client::<SetParametersRequest, SetParametersResponse>(
            ServiceMapping::Enhanced,
            &Name::parse("/param_node/set_parameters").unwrap(),
            &ServiceTypeName::new("rcl_interfaces", "SetParameters"),
            sq.clone(),
            sq.clone(),
        )
        .unwrap();
    let get = tool
        .node_mut()
        .create_client::<GetParametersRequest, GetParametersResponse>(
            ServiceMapping::Enhanced,
            &Name::parse("/param_node/get_parameters").unwrap(),
            &ServiceTypeName::new("rcl_interfaces", "GetParameters"),
            sq.clone(),
            sq.clone(),
        )
        .unwrap();
    let list = tool
        .node_mut()
        .create_client::<ListParametersRequest, ListParametersResponse>(
            ServiceMapping::Enhanced,
            &Name::parse("/param_node/list_parameters").unwrap(),
            &ServiceTypeName::new("rcl_interfaces", "ListParameters"),
            sq.clone(),
            sq,
        )
        .unwrap();

    let listed = tool
        .call(
            &list,
            ListParametersRequest {
                prefixes: vec![],
                depth: 0,
            },
            TIMEOUT,
        )
        .await
        .unwrap();
    for name in ["rate_hz", "grasp.opening", "grasp.attempts", "use_sim_time"] {
        assert!(
            listed.result.names.iter().any(|n| n == name),
            "{name} not in {:?}",
            listed.result.names
        );
    }

    let param = |name: &str, value| {
        Parameter {
            name: name.into(),
            value,
        }
        .into()
    };
    let req = SetParametersRequest {
        parameter: vec![
            param("grasp.opening", ParameterValue::Double(0.06)),
            param("grasp.attempts", ParameterValue::Integer(-2)),
            param("grasp.width", ParameterValue::Double(1.0)),
        ],
    };
    let results = tool.call(&set, req, TIMEOUT).await.unwrap().results;
    let ok: Vec<bool> = results.iter().map(|r| r.successful).collect();
    assert_eq!(ok, [true, false, false], "{results:?}");
    assert!(
        results[1].reason.contains("grasp.attempts"),
        "{}",
        results[1].reason
    );

    let req = GetParametersRequest {
        names: vec![
            "grasp.opening".into(),
            "grasp.attempts".into(),
            "rate_hz".into(),
        ],
    };
    let values: Vec<ParameterValue> = tool
        .call(&get, req, TIMEOUT)
        .await
        .unwrap()
        .values
        .into_iter()
        .map(ParameterValue::from)
        .collect();
    assert_eq!(
        values,
        [
            ParameterValue::Double(0.06),
            ParameterValue::Integer(3),
            ParameterValue::Double(5.0)
        ]
    );

    tokio::time::timeout(TIMEOUT, watch.wait_for(|p| p.grasp.opening == 0.06))
        .await
        .expect("watch in time")
        .unwrap();
    assert_eq!(
        node.params(),
        Params {
            rate_hz: 5.0,
            grasp: GraspParams {
                opening: 0.06,
                attempts: 3
            }
        }
    );
}
