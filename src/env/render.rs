//! Pictures of an environment's world (feature `render`): what Gymnasium's
//! `render_mode="rgb_array"` returns. The same renderer as `grasplab render`: the hand's visual
//! geometry, the objects' surfaces and the taxels coloured by pressure, seen by the front camera.
//! The camera frames hand and object at the episode's first picture and stays there for the
//! episode, so the lift shows.

use crate::render::{CameraPreset, Focus, HandLook, Layers, ObjectLooks, Pads, Renderer, RgbaImage, colormap, scene};

use super::GraspEnv;

/// A renderer with the looks of one environment's hand and objects, made on the first picture.
pub struct EnvCamera {
    renderer: Renderer,
    size: [u32; 2],
    looks: Option<(HandLook, ObjectLooks)>,
    /// The episode framed, and how.
    framing: Option<(u64, Focus)>,
}

/// Room around the first picture's framing for what the episode does next (the lift).
const FRAMING_MARGIN: f32 = 1.3;

impl EnvCamera {
    /// A renderer for pictures of `size` (width, height, pixels): an error when no graphics
    /// adapter, not even a software one, is found, or the size is impossible.
    pub fn new(size: [u32; 2]) -> Result<EnvCamera, String> {
        let renderer = Renderer::new().map_err(|e| e.to_string())?;
        renderer.gpu.check_size(size).map_err(|e| e.to_string())?;
        Ok(EnvCamera {
            renderer,
            size,
            looks: None,
            framing: None,
        })
    }

    /// Picture size: width, height.
    pub fn size(&self) -> [u32; 2] {
        self.size
    }

    /// The environment's world now, RGBA: an error before a successful reset.
    pub fn picture(&mut self, env: &GraspEnv) -> Result<RgbaImage, String> {
        let session = env
            .session()
            .ok_or("nothing to render: the environment has no running episode (its last reset failed)")?;
        let models = session.models();
        let (look, objects) = self.looks.get_or_insert_with(|| {
            // A visual that cannot be drawn falls back to the link's collision shapes.
            let look = HandLook::visual(&models.hand).unwrap_or_else(|_| HandLook::collision(&models.hand));
            (look, ObjectLooks::of(&models.objects))
        });
        let live = session.live();
        let snapshot = live.trial.snapshot();
        let values = &live.sensor.last.values;
        let peak = values.iter().copied().fold(0.0f32, f32::max);
        let pads = Pads {
            hand: &models.hand,
            layout: &models.layout,
            values,
            max_kpa: colormap::pressure_scale(peak, models.hand.skin.saturation_kpa as f32),
        };
        let target = models.scene.target;
        let layers = Layers {
            hand: Some(look),
            objects: Some(objects),
            pads: Some(&pads),
            contacts: None,
        };
        let list = scene::build(&snapshot, target, &layers, &Default::default());
        let episode = env.episode();
        let focus = match self.framing {
            Some((e, focus)) if e == episode => focus,
            _ => {
                let mut focus = scene::focus(&snapshot, target, Some(&pads));
                focus.radius *= FRAMING_MARGIN;
                self.framing = Some((episode, focus));
                focus
            }
        };
        let camera = CameraPreset::Front.camera(&focus);
        self.renderer
            .render(&list, &camera, self.size)
            .map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::EnvConfig;

    /// A picture shows the world: not one flat colour, and the hand moves it between frames.
    #[test]
    fn pictures_show_the_world_and_change_as_it_moves() {
        let mut camera = match EnvCamera::new([96, 72]) {
            Ok(c) => c,
            Err(e) if std::env::var_os("CI").is_none() => {
                eprintln!("skipped: no graphics adapter here ({e})");
                return;
            }
            Err(e) => panic!("{e}"),
        };
        let mut env = GraspEnv::new(EnvConfig::new("barrett", "cylinder")).unwrap();
        let first = camera.picture(&env).unwrap();
        assert_eq!(first.dimensions(), (96, 72));
        let px = first.as_raw();
        assert!(px.chunks(4).any(|p| p != &px[..4]), "not one flat colour");
        // Down, towards the object, for a third of a second.
        let mut down = [0.0; crate::env::ACTION_LEN];
        down[2] = -1.0;
        for _ in 0..10 {
            env.step(&down).unwrap();
        }
        let later = camera.picture(&env).unwrap();
        let changed = first
            .as_raw()
            .iter()
            .zip(later.as_raw())
            .filter(|(a, b)| a != b)
            .count();
        assert!(changed > 100, "the hand moved: {changed} bytes changed");
        assert!(EnvCamera::new([0, 10]).is_err());
    }
}
