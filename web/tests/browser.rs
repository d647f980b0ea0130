//! Component tests in a real browser (wasm-bindgen-test through
//! chromedriver, see `tests/web/run.sh` and `web/webdriver.json`): the parts
//! of the app that only exist in a browser — canvases, localStorage, the
//! address bar, `fetch` — exercised one at a time, below the end-to-end test.
#![cfg(target_arch = "wasm32")]

use mapit_core::metrics::{GRID, ROW0};
use mapit_core::{BevClass, Pose};
use mapit_web::{city::City, config, draw, net, state};
use wasm_bindgen::JsCast;
use wasm_bindgen_test::*;

wasm_bindgen_test_configure!(run_in_browser);

fn canvas(id: &str) -> web_sys::HtmlCanvasElement {
    let doc = web_sys::window().unwrap().document().unwrap();
    if let Some(e) = doc.get_element_by_id(id) {
        return e.dyn_into().unwrap();
    }
    let c = doc.create_element("canvas").unwrap();
    c.set_id(id);
    doc.body().unwrap().append_child(&c).unwrap();
    c.dyn_into().unwrap()
}

fn pixels(id: &str) -> (u32, u32, Vec<u8>) {
    let c = canvas(id);
    let ctx: web_sys::CanvasRenderingContext2d =
        c.get_context("2d").unwrap().unwrap().dyn_into().unwrap();
    let (w, h) = (c.width(), c.height());
    let data = ctx
        .get_image_data(0.0, 0.0, w as f64, h as f64)
        .unwrap()
        .data()
        .0;
    (w, h, data)
}

/// The sample's mask at pose `hel-05` (Unioninkatu) for a heading.
fn sample_mask(heading: f64) -> mapit_core::BevMask {
    let mut city = City::parse(
        include_bytes!("../../static/sample/helsinki.osm.pbf"),
        "the sample",
    )
    .unwrap();
    let pose = Pose {
        id: "t".into(),
        lat: 60.1687974,
        lon: 24.9509871,
        heading,
    };
    city.render("mapit", &pose, || 0.0).unwrap().mask
}

#[wasm_bindgen_test]
fn the_mask_canvas_holds_the_masks_colours() {
    canvas(draw::MASK);
    let mask = sample_mask(177.8);
    draw::mask(&mask, None, Some(54.0)).unwrap();
    let (w, h, px) = pixels(draw::MASK);
    assert_eq!((w, h), (224, 224));
    let rgb = mask.to_rgb();
    // Rows above Mapper's window carry no overlay: exactly the palette.
    let mut compared = 0;
    for i in 0..(ROW0 - 1) * 224 {
        assert_eq!(&px[i * 4..i * 4 + 3], &rgb[i * 3..i * 3 + 3], "pixel {i}");
        assert_eq!(px[i * 4 + 3], 255);
        compared += 1;
    }
    assert!(compared > 2000);
}

#[wasm_bindgen_test]
fn the_visibility_overlay_only_darkens_hidden_pixels() {
    canvas(draw::MASK);
    let mask = sample_mask(90.0);
    let vis = mapit_bev::visibility_mask(&mask, 0);
    assert!(
        vis.visible_count() < 224 * 224,
        "the sample hides something"
    );
    draw::mask(&mask, Some(&vis), None).unwrap();
    let (_, _, px) = pixels(draw::MASK);
    let rgb = mask.to_rgb();
    for i in 0..(ROW0 - 1) * 224 {
        let same = px[i * 4..i * 4 + 3] == rgb[i * 3..i * 3 + 3];
        assert_eq!(same, vis.data[i] == mapit_core::mask::VISIBLE, "pixel {i}");
    }
}

#[wasm_bindgen_test]
fn the_prediction_canvas_paints_classes_over_half_and_greys_the_rest() {
    canvas(draw::PRED);
    let n = GRID * GRID;
    let mut prob = vec![0.1f32; 6 * n];
    let mut valid = vec![true; n];
    // Road (Mapper channel 0) in the left half; building (3) over it in the top rows.
    for r in 0..GRID {
        for c in 0..GRID / 2 {
            prob[r * GRID + c] = 0.9;
        }
    }
    for c in 0..GRID {
        prob[3 * n + c] = 0.8;
    }
    valid[GRID * 50 + 99] = false;
    draw::prediction(&prob, &valid).unwrap();
    let (w, h, px) = pixels(draw::PRED);
    assert_eq!((w, h), (100, 100));
    let at = |r: usize, c: usize| &px[(r * GRID + c) * 4..(r * GRID + c) * 4 + 3];
    assert_eq!(at(10, 10), BevClass::Road.color());
    assert_eq!(at(10, 80), [255, 255, 255]);
    // Building is painted after road in the shared paint order.
    assert_eq!(at(0, 10), BevClass::Building.color());
    assert_eq!(at(50, 99), [222, 222, 222]);
}

#[wasm_bindgen_test]
fn the_token_lives_in_local_storage_until_forgotten() {
    config::store_token(Some("MLY|test|123456789"));
    assert_eq!(
        config::stored_token().as_deref(),
        Some("MLY|test|123456789")
    );
    config::store_token(None);
    assert_eq!(config::stored_token(), None);
    let raw = web_sys::window()
        .unwrap()
        .local_storage()
        .unwrap()
        .unwrap()
        .get_item("mapit.mapillary-token")
        .unwrap();
    assert_eq!(raw, None);
}

#[wasm_bindgen_test]
fn the_view_goes_to_the_address_bar_and_back() {
    let v = state::ViewState {
        map: Some((55.698, 13.195, 17.0)),
        image: Some("lund-03".into()),
        at: None,
        fov: None,
        style: Some("mia-2024".into()),
        cpu: false,
        threads: None,
    };
    state::write(&v);
    let hash = web_sys::window().unwrap().location().hash().unwrap();
    assert!(hash.contains("image=lund-03"), "{hash}");
    assert_eq!(state::read().image.as_deref(), Some("lund-03"));
    assert_eq!(state::read().style.as_deref(), Some("mia-2024"));
}

#[wasm_bindgen_test]
async fn fetch_answers_come_back_with_status_and_bytes() {
    let a = net::send(&net::Call::get(
        "data:application/octet-stream;base64,AAEC/w==",
    ))
    .await
    .unwrap();
    assert_eq!((a.status, a.body.as_slice()), (200, &[0u8, 1, 2, 255][..]));
    let seen = std::cell::Cell::new(0u64);
    let b = net::get_with_progress("data:text/plain,hello", &[], 10_000, |got, _| seen.set(got))
        .await
        .unwrap();
    assert_eq!(b.body, b"hello");
    assert_eq!(seen.get(), 5);
    // No server on port 9 of this machine: an error, not a panic.
    let e = net::send(&net::Call::get("http://127.0.0.1:9/nothing")).await;
    assert!(e.is_err());
}

#[wasm_bindgen_test]
fn chromium_validates_the_relaxed_simd_probe() {
    // Chromium has run relaxed SIMD since 114: the page starts the
    // relaxed-SIMD worker there (the e2e test turns it off and gets the
    // SIMD128 one).
    assert!(mapit_web::worker::has_relaxed_simd());
}
