//! The four nodes' logic chained without DDS (the messages they would exchange are
//! passed by hand): an episode through the node logic equals the in-process runner's.

use std::sync::Arc;
use std::time::{Duration, Instant};

use camera_sim::{CameraSim, CameraSimParams, ViewMessages};
use grasp_synthesizer::{GraspService, GraspSynthesizerParams};
use stitcher::{StitcherNode, StitcherParams};
use vantage_episode::{EpisodeConfig, run_sim_episode};
use vantage_msgs::builtin_interfaces::Time;
use vantage_msgs::sensor_msgs::PointCloud2;
use vantage_msgs::vantage_msgs::{
    ResetSceneRequest, SynthesizeGraspRequest, SynthesizeGraspResponse, ViewsphereStep,
};
use viewpoint_policy::{EpisodeSpec, Link, LinkError, PolicyParams, run_episode};

/// camera_sim -> stitcher -> grasp_synthesizer, with a fake clock.
struct Direct {
    camera: CameraSim,
    stitcher: StitcherNode,
    grasp: GraspService,
    clock: i32,
    latest: Option<[PointCloud2; 3]>,
}

impl Direct {
    fn stamp(&self) -> Time {
        Time {
            sec: self.clock,
            nanosec: 0,
        }
    }

    fn tick(&mut self) -> Time {
        self.clock += 1;
        Time {
            sec: self.clock,
            nanosec: 0,
        }
    }

    fn deliver(&mut self, view: ViewMessages) {
        // The cloud before its /tf: the stitcher must hold it.
        self.stitcher.on_cloud(&view.cloud, Instant::now()).unwrap();
        assert!(self.stitcher.process(Instant::now()).is_empty());
        self.stitcher.on_tf(&view.tf, false);
        let mut fused = self.stitcher.process(Instant::now());
        assert_eq!(fused.len(), 1);
        let f = fused.pop().unwrap().unwrap();
        self.latest = Some([f.object, f.table, f.unexplored]);
    }
}

impl Link for &mut Direct {
    fn now(&self) -> Time {
        self.stamp()
    }

    fn send_step(&mut self, msg: ViewsphereStep) -> Result<(), LinkError> {
        let stamp = self.tick();
        let view = self
            .camera
            .step(&msg, stamp)
            .map_err(|e| LinkError::Publish(e.into()))?;
        self.deliver(view);
        Ok(())
    }

    fn wait_views(
        &mut self,
        after: Time,
        timeout: Duration,
    ) -> Result<[PointCloud2; 3], LinkError> {
        let views = self
            .latest
            .clone()
            .ok_or(LinkError::NoViews { after, timeout })?;
        assert!(views.iter().all(|v| v.header.stamp > after));
        Ok(views)
    }

    fn synthesize(
        &mut self,
        req: SynthesizeGraspRequest,
        _t: Duration,
    ) -> Result<SynthesizeGraspResponse, LinkError> {
        Ok(self.grasp.handle(&req, self.stamp()).response)
    }
}

#[test]
fn node_logic_episodes_equal_in_process_episodes() {
    let robot = Arc::new(vantage_sim::Robot::default_arm());
    let config = EpisodeConfig::default();
    let params = PolicyParams::default();
    let mut steps_seen = Vec::new();
    for (object, seed, policy) in [
        ("drill", 3u64, "heuristic"),
        ("bowl", 5, "heuristic"),
        ("square_prism", 2, "random"),
        ("glass", 4, "heuristic"),
        ("rectangular_prism", 8, "random"),
    ] {
        let mut direct = Direct {
            camera: CameraSim::new(CameraSimParams::default()).unwrap(),
            stitcher: StitcherNode::new(StitcherParams::default()).unwrap(),
            grasp: GraspService::new(GraspSynthesizerParams::default()),
            clock: 100,
            latest: None,
        };
        let (_, statics) = direct.camera.static_messages(Time::default()).unwrap();
        direct.stitcher.on_tf(&statics, true);
        let reset_time = direct.stamp();
        let stamp = direct.tick();
        let (reply, view) = direct.camera.reset(
            &ResetSceneRequest {
                object: object.into(),
                seed,
            },
            stamp,
        );
        assert!(reply.success, "{}", reply.reason);
        direct.deliver(view.unwrap());

        let mut p = params.build_policy(policy, seed).unwrap();
        let spec = EpisodeSpec {
            object: object.into(),
            seed,
            policy: p.name().into(),
        };
        let got = run_episode(
            &mut direct,
            &params,
            &robot,
            p.as_mut(),
            &spec,
            &reply,
            reset_time,
        );

        let mut p = vantage_policy::policy_from_spec(policy, seed).unwrap();
        let want = run_sim_episode(object, seed, p.as_mut(), robot.clone(), &config).unwrap();
        let ctx = format!("{object} seed {seed} {policy}:\nnodes {got:?}\nin-process {want:?}");
        assert_eq!(got.success, want.success, "{ctx}");
        assert_eq!(got.steps, want.steps, "{ctx}");
        assert_eq!(got.reason, want.reason, "{ctx}");
        let dirs: Vec<u8> = want.directions().iter().map(|d| d.index() as u8).collect();
        assert_eq!(got.directions, dirs, "{ctx}");
        let q: Vec<f64> = want.qualities().iter().map(|q| f64::from(*q)).collect();
        assert_eq!(got.qualities, q, "{ctx}");
        if let Some(g) = &want.grasp {
            let p = &got.grasp.pose.pose.position;
            assert_eq!(
                (p.x, p.y, p.z),
                (
                    g.pose.translation.x,
                    g.pose.translation.y,
                    g.pose.translation.z
                ),
                "{ctx}"
            );
        }
        steps_seen.push(want.steps);
    }
    println!("steps per episode: {steps_seen:?}");
    assert!(
        steps_seen.iter().any(|s| *s >= 2),
        "no multi-step episode: {steps_seen:?}"
    );
}
