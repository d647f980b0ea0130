//! The prediction actions: loading Mapper's weights (URL with the Cache
//! API, or a local file) into the Mapper worker, running Mapper on the
//! current photo there (with its stages shown and a Cancel), and scoring
//! its prediction against the current mask.

use std::rc::Rc;

use leptos::prelude::*;
use mapit_core::metrics::{self, Scores};
use mapit_core::BevClass;
use wasm_bindgen::{JsCast, JsValue};

use crate::app::{expose, now, with, PredState, Ui, WeightsSource, WeightsState};
use crate::worker::{Mapper, OnProgress, OnStage, Source};
use crate::{draw, model};

/// Per-class IoU of the current prediction against the current mask.
pub(crate) fn update_scores(ui: Ui) {
    let PredState::Done { ms, .. } = ui.prediction.get_untracked() else {
        return;
    };
    let scores = with(|h| {
        let (p, m) = (h.prediction.as_ref()?, h.mask.as_ref()?);
        let flood = h.visibility.as_ref().map(|v| v.data.as_slice());
        let mut s = Scores::default();
        s.add(
            p.probabilities.data(),
            &metrics::observable(&p.valid, flood),
            m,
        );
        Some(s)
    });
    let (iou, miou) = match scores {
        Some(s) => {
            let iou: Vec<(String, f64)> = BevClass::MAPPER
                .iter()
                .zip(s.iou())
                .map(|(c, v)| (c.name().to_string(), v))
                .collect();
            let arr = js_sys::Array::new();
            for (_, v) in &iou {
                arr.push(&JsValue::from_f64(*v));
            }
            expose("iou", &arr.into());
            (Some(iou), Some(s.miou_macro()))
        }
        None => (None, None),
    };
    ui.prediction.set(PredState::Done { ms, iou, miou });
}

pub(crate) fn run_prediction(ui: Ui) {
    let (model, input) = with(|h| (h.model.clone(), h.input.clone()));
    let (Some(model), Some(input)) = (model, input) else {
        return;
    };
    let generation = with(|h| h.generation);
    ui.prediction
        .set(PredState::Running("sending the photo to the worker".into()));
    leptos::task::spawn_local(async move {
        let t0 = now();
        expose("predictStart", &JsValue::from_f64(t0));
        // When each stage began (the benchmark's split of the time).
        expose("stages", &js_sys::Array::new().into());
        let result = model
            .predict(&input, &|id| with(|h| h.prediction_id = id))
            .await;
        if !ui.current(generation) {
            return;
        }
        match result {
            Ok(p) => {
                let ms = now() - t0;
                let drawn = draw::prediction(p.probabilities.data(), &p.valid);
                expose(
                    "prob",
                    &js_sys::Float32Array::from(p.probabilities.data()).into(),
                );
                let valid: Vec<u8> = p.valid.iter().map(|&v| v as u8).collect();
                expose("valid", &js_sys::Uint8Array::from(valid.as_slice()).into());
                expose("backend", &JsValue::from_str(&model.loaded.backend));
                expose(
                    "weightStorage",
                    &JsValue::from_str(&model.loaded.weight_storage),
                );
                expose("predictMs", &JsValue::from_f64(ms));
                expose("threads", &JsValue::from_f64(model.loaded.threads as f64));
                expose("memoryBytes", &JsValue::from_f64(p.memory as f64));
                // Which photo and camera this prediction is for (a new field
                // of view makes a new one).
                if let Some((id, fov)) = with(|h| h.photo.as_ref().map(|p| (p.id.clone(), p.fov())))
                {
                    expose(
                        "predictedFor",
                        &JsValue::from_str(&format!("{id}@{fov:.1}")),
                    );
                }
                with(|h| h.prediction = Some(p));
                match drawn {
                    Ok(()) => {
                        ui.prediction.set(PredState::Done {
                            ms,
                            iou: None,
                            miou: None,
                        });
                        update_scores(ui);
                    }
                    Err(e) => ui.prediction.set(PredState::Failed(e)),
                }
            }
            Err(e) => {
                draw::clear(draw::PRED);
                if !matches!(ui.prediction.get_untracked(), PredState::Failed(_)) {
                    ui.prediction.set(PredState::Failed(e));
                }
            }
        }
    });
}

/// The message of a prediction the visitor cancelled.
pub(crate) const PREDICTION_CANCELLED: &str =
    "Cancelled. Mapper restarts in a new worker (the weights come from the browser's cache); \
     pick a photo again to predict.";

/// Stops the forward pass in progress: the worker is terminated, and a new
/// one gets the same weights again.
pub(crate) fn cancel_prediction(ui: Ui) {
    let Some(model) = with(|h| h.model.take()) else {
        return;
    };
    model.terminate(PREDICTION_CANCELLED);
    ui.prediction
        .set(PredState::Failed(PREDICTION_CANCELLED.into()));
    draw::clear(draw::PRED);
    match with(|h| h.weights_source.clone()) {
        Some(WeightsSource::Url(url)) => load_weights(ui, url),
        Some(WeightsSource::File(file)) => load_file(ui, file),
        None => {}
    }
}

/// Loads weights from a file the visitor picked.
pub(crate) fn load_file(ui: Ui, file: web_sys::File) {
    ui.weights.set(WeightsState::Loading {
        got: 0,
        total: Some(file.size() as u64),
    });
    leptos::task::spawn_local(async move {
        match model::read_array(&file).await {
            Ok(b) => {
                with(|h| h.weights_source = Some(WeightsSource::File(file.clone())));
                use_weights(ui, b, &file.name(), "from a local file").await
            }
            Err(e) => ui.weights.set(WeightsState::Failed(e)),
        }
    });
}

pub(crate) fn load_weights(ui: Ui, url: String) {
    ui.weights.set(WeightsState::Loading {
        got: 0,
        total: None,
    });
    // A new download supersedes one still running.
    model::cancel_loading();
    leptos::task::spawn_local(async move {
        with(|h| h.weights_source = Some(WeightsSource::Url(url.clone())));
        start_mapper(ui, Source::Url(url.clone()), &url, None).await;
    });
}

/// Weights the page already has (a local file).
pub(crate) async fn use_weights(ui: Ui, bytes: js_sys::Uint8Array, source: &str, origin: &str) {
    model::cancel_loading();
    start_mapper(ui, Source::Bytes(bytes), source, Some(origin)).await;
}

/// Adds `[stage, time]` to `window.mapitState.stages`.
fn record_stage(stage: &str) {
    let stages = web_sys::window()
        .and_then(|w| js_sys::Reflect::get(&w, &"mapitState".into()).ok())
        .and_then(|s| js_sys::Reflect::get(&s, &"stages".into()).ok())
        .and_then(|a| a.dyn_into::<js_sys::Array>().ok());
    if let Some(a) = stages {
        a.push(&js_sys::Array::of2(&stage.into(), &JsValue::from_f64(now())).into());
    }
}

/// Starts the Mapper worker with `weights` (the worker downloads a URL
/// itself, reporting progress), then predicts the current photo.
async fn start_mapper(ui: Ui, weights: Source, source: &str, origin: Option<&str>) {
    let mine = model::generation();
    let current = move || model::generation() == mine;
    ui.busy.set("Starting Mapper in a Web Worker …".into());
    let on_stage: OnStage = Rc::new(move |id, stage| {
        if id == 0 {
            if current() {
                ui.busy.set(format!("Mapper: {stage} …"));
            }
        } else if with(|h| h.prediction_id) == id
            && matches!(ui.prediction.get_untracked(), PredState::Running(_))
        {
            record_stage(&stage);
            ui.prediction.set(PredState::Running(stage));
        }
    });
    let on_progress: OnProgress = Rc::new(move |got, total| {
        if current() {
            ui.weights.set(WeightsState::Loading { got, total })
        }
    });
    let started = Mapper::start(
        weights,
        source,
        ui.force_cpu.get_untracked(),
        ui.view.get_untracked().threads,
        on_stage,
        on_progress,
    )
    .await;
    if !current() {
        // Cancelled or superseded: the page already says what happened.
        return;
    }
    ui.busy.set(String::new());
    let mapper = match started {
        Ok(m) => m,
        Err(e) => {
            ui.weights.set(WeightsState::Failed(e));
            return;
        }
    };
    let origin = origin.unwrap_or(if mapper.loaded.from_cache {
        "from the browser cache"
    } else {
        "downloaded"
    });
    let summary = format!(
        "Mapper weights: ViT {} blocks × {} wide, {:.1} MB, {origin} ({source}).",
        mapper.loaded.depth,
        mapper.loaded.width,
        mapper.loaded.size as f64 / 1e6
    );
    ui.backend_note.set(Some(mapper.loaded.note.clone()));
    // A thread that fails between predictions ends the worker: the page
    // says so now, not at the next photo (which then fails the same way).
    mapper.on_failure(Rc::new(move |why| {
        if current() {
            draw::clear(draw::PRED);
            ui.prediction.set(PredState::Failed(why));
        }
    }));
    with(|h| h.model = Some(Rc::new(mapper)));
    ui.weights.set(WeightsState::Ready(summary));
    run_prediction(ui);
}
