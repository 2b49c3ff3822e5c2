//! Fitting several components in parallel: order, determinism regardless of thread count,
//! the model file's bytes, and a bad component named in the error.

use glam::Vec2;
use inbetween::keymotion::Interpolation;
use inbetween::keymotion::file::KeyMotionModel;
use inbetween::keymotion::fit::{ComponentInput, fit_components};
use inbetween::regress::{FieldSettings, SamplerSettings};
use nalgebra::{Point2, Vector2};

fn component(name: &str, centre: Point2<f64>, radius: f64, n: usize) -> ComponentInput {
    let anchors: Vec<Point2<f64>> = (0..n)
        .map(|i| {
            let t = i as f64 / n as f64 * std::f64::consts::TAU;
            centre + Vector2::new(radius * t.cos(), 1.4 * radius * t.sin())
        })
        .collect();
    let targets = anchors
        .iter()
        .map(|u| {
            u + Vector2::new(
                0.05 * (u.y - centre.y),
                2.0 + 0.3 * ((u.x - centre.x) * 0.2).sin(),
            )
        })
        .collect();
    let pieces = vec![
        anchors
            .iter()
            .map(|p| Vec2::new(p.x as f32, p.y as f32))
            .collect(),
    ];
    ComponentInput {
        name: name.into(),
        anchors,
        targets,
        pieces,
        bone: None,
    }
}

fn settings() -> FieldSettings {
    FieldSettings {
        sampler: SamplerSettings {
            burn_in: 300,
            samples: 600,
            seed: 9,
            ..SamplerSettings::default()
        },
        ..FieldSettings::default()
    }
}

#[test]
fn components_fit_in_parallel_deterministically_and_in_order() {
    let inputs = vec![
        component("head", Point2::new(40.0, 20.0), 12.0, 60),
        component("body", Point2::new(40.0, 60.0), 20.0, 80),
        component("leg", Point2::new(30.0, 100.0), 8.0, 40),
    ];
    let model_bytes = |threads: usize| {
        let calls = std::sync::Mutex::new(Vec::new());
        let results = fit_components(
            &inputs,
            &settings(),
            Interpolation::Linear,
            threads,
            &|done, name| {
                calls.lock().unwrap().push((done, name.to_string()));
            },
        )
        .unwrap();
        let calls = calls.into_inner().unwrap();
        assert_eq!(calls.len(), 3);
        assert_eq!(calls.iter().map(|c| c.0).max(), Some(3));
        let names: Vec<&str> = results.iter().map(|r| r.fitted.name.as_str()).collect();
        assert_eq!(names, ["head", "body", "leg"]);
        for r in &results {
            assert_eq!(r.fitted.key_motions.contours.len(), 10);
            assert!(
                r.fitted.summary.residual_rms < 1.0,
                "{:?}",
                r.fitted.summary
            );
        }
        KeyMotionModel {
            inputs_hash: "0123456789abcdef".into(),
            components: results.into_iter().map(|r| r.fitted).collect(),
            series: Default::default(),
        }
        .to_bytes()
        .unwrap()
    };
    assert_eq!(model_bytes(1), model_bytes(2));
}

#[test]
fn a_component_with_too_few_anchors_is_named() {
    let inputs = vec![
        component("body", Point2::new(40.0, 60.0), 20.0, 40),
        component("finger", Point2::new(10.0, 10.0), 2.0, 5),
    ];
    let err =
        fit_components(&inputs, &settings(), Interpolation::Rigid, 2, &|_, _| {}).unwrap_err();
    assert_eq!(err.name, "finger");
    assert_eq!(
        err.to_string(),
        "component `finger`: 5 anchors given; the regression needs at least 8"
    );
}

#[test]
fn a_component_with_collinear_anchors_is_named() {
    let mut flat = component("arm", Point2::new(40.0, 60.0), 20.0, 40);
    for p in &mut flat.anchors {
        p.y = 60.0;
    }
    let inputs = vec![component("body", Point2::new(40.0, 60.0), 20.0, 40), flat];
    let err =
        fit_components(&inputs, &settings(), Interpolation::Linear, 2, &|_, _| {}).unwrap_err();
    assert_eq!(err.name, "arm");
    assert!(err.to_string().contains("lie on a line"), "{err}");
}
