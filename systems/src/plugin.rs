//! The plugin: the stages as chained system sets in a schedule of the user's choice.

use crate::collision_resolve::{build_body_colliders, resolve_collisions, resolve_garment_layers};
use crate::deform::{ActiveDeformer, deform_garments};
use crate::mesh_rebuild::{rebuild_meshes, update_visible_skin};
use crate::normal_map_render::{follow_map_resolution, render_body_maps};
use crate::pose_update::{advance_clock, update_poses};
use crate::resources::{BodyModelResource, FrameClock, RuntimeConfig};
use crate::stage_timing::{StageTimings, add_stage_timing};
use crate::style_decode::decode_styles;
use bevy_app::{App, Plugin, TaskPoolOptions, TaskPoolPlugin, Update};
use bevy_ecs::prelude::*;
use bevy_ecs::schedule::{InternedScheduleLabel, ScheduleLabel};
use deepcloth::body::BodyModel;

/// The runtime's stages, in order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DeepClothSystems {
    /// Decode changed garment styles (ParamNet), advance the clock, pull poses from clips and
    /// streams, resample, skin the body.
    PoseUpdate,
    /// Render each body's root-frame normal and position maps.
    NormalMapRender,
    /// Deform the garments (the frame-level deformer: skinned now, AnimNet later).
    AnimNetDecode,
    /// Push garment vertices out of their posed body.
    CollisionResolve,
    /// Turn the resolved vertices into the final meshes.
    MeshRebuild,
}

impl DeepClothSystems {
    /// The stages in the order they run: the one list the set chain and the stage timing are
    /// made from.
    pub const ALL: [DeepClothSystems; 5] = [
        DeepClothSystems::PoseUpdate,
        DeepClothSystems::NormalMapRender,
        DeepClothSystems::AnimNetDecode,
        DeepClothSystems::CollisionResolve,
        DeepClothSystems::MeshRebuild,
    ];
}

/// Adds the resources and the stages to a schedule (`Update` unless
/// [`DeepClothPlugin::in_schedule`] says otherwise).
pub struct DeepClothPlugin {
    /// The body model.
    pub model: BodyModel,
    /// Configuration.
    pub config: RuntimeConfig,
    /// The schedule the stages run in.
    pub schedule: InternedScheduleLabel,
}

impl DeepClothPlugin {
    /// The plugin for `model` with `config`, its stages in `Update`.
    pub fn new(model: BodyModel, config: RuntimeConfig) -> Self {
        DeepClothPlugin {
            model,
            config,
            schedule: Update.intern(),
        }
    }

    /// The same plugin with its stages in `schedule` (say `FixedUpdate`, to step the crowd at
    /// a fixed rate inside a game's frame loop).
    pub fn in_schedule(mut self, schedule: impl ScheduleLabel) -> Self {
        self.schedule = schedule.intern();
        self
    }
}

impl Plugin for DeepClothPlugin {
    fn build(&self, app: &mut App) {
        let schedule = self.schedule;
        app.insert_resource(self.config)
            .init_resource::<FrameClock>()
            .insert_resource(BodyModelResource::new(
                &self.model,
                self.config.map_resolution,
            ))
            .init_resource::<ActiveDeformer>()
            .init_resource::<StageTimings>()
            .init_resource::<crate::style_decode::StyleDecodeStats>();
        // The order of the stages, from the one list.
        for pair in DeepClothSystems::ALL.windows(2) {
            app.configure_sets(schedule, pair[1].after(pair[0]));
        }
        use DeepClothSystems as S;
        app.add_systems(
            schedule,
            (
                (decode_styles, advance_clock, update_poses)
                    .chain()
                    .in_set(S::PoseUpdate),
                (follow_map_resolution, render_body_maps)
                    .chain()
                    .in_set(S::NormalMapRender),
                deform_garments.in_set(S::AnimNetDecode),
                (
                    build_body_colliders,
                    resolve_collisions,
                    resolve_garment_layers,
                )
                    .chain()
                    .in_set(S::CollisionResolve),
                (rebuild_meshes, update_visible_skin).in_set(S::MeshRebuild),
            ),
        );
        add_stage_timing(app, schedule);
    }
}

/// An app with the plugin, its task pools sized for a 2-core machine, ready to step headless
/// (`app.update()` a frame): what the crowd command, the examples and the tests start from.
pub fn headless_app(model: &BodyModel, config: RuntimeConfig) -> App {
    let mut app = App::new();
    app.add_plugins(two_core_task_pools());
    app.add_plugins(DeepClothPlugin::new(model.clone(), config));
    app.finish();
    app.cleanup();
    app
}
/// Task pools for a 2-core machine: bevy's default split leaves one compute thread there, so
/// nothing would run in parallel (see `../shared/notes/STACK.md`).
pub fn two_core_task_pools() -> TaskPoolPlugin {
    let mut options = TaskPoolOptions::default();
    options.compute.min_threads = 2;
    TaskPoolPlugin {
        task_pool_options: options,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BodyShape, PoseSource, PosedBodyState, StageTimings};
    use bevy_ecs::schedule::ScheduleLabel;
    use deepcloth::body::MacroParams;
    use deepcloth::motion::RetargetedClip;
    use deepcloth::rig::Pose;
    use std::sync::Arc;

    #[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
    struct Step;

    #[test]
    fn the_stages_run_in_the_schedule_the_user_names() {
        let model = BodyModel::load_default().unwrap();
        let body = Arc::new(model.shape(&MacroParams::default()).unwrap());
        let clip = RetargetedClip {
            poses: vec![Pose::rest(body.skeleton.len()); 4],
            frame_time: 1.0 / 30.0,
        };
        let mut app = App::new();
        app.add_plugins(two_core_task_pools());
        app.add_plugins(DeepClothPlugin::new(model, RuntimeConfig::default()).in_schedule(Step));
        app.finish();
        app.cleanup();
        let e = app
            .world_mut()
            .spawn((
                BodyShape(body),
                PoseSource::Clip {
                    clip: Arc::new(clip),
                    offset: 0.0,
                    looping: true,
                },
            ))
            .id();
        // `Update` does not hold the stages: nothing moves.
        app.update();
        assert_eq!(app.world().resource::<FrameClock>().frame, 0);
        assert!(app.world().get::<PosedBodyState>(e).unwrap().0.is_none());
        for _ in 0..2 {
            app.world_mut().run_schedule(Step);
        }
        let w = app.world();
        assert_eq!(w.resource::<FrameClock>().frame, 2);
        assert_eq!(w.resource::<StageTimings>().frames, 2);
        assert!(w.get::<PosedBodyState>(e).unwrap().0.is_some());
    }
}
