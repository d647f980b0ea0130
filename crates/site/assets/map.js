/* mapit dataset site: the map of all images, coloured by split.
 *
 * Reads the per-place point files (data/points-<place>.js, which push onto
 * window.mapitPoints; a big place's file holds an overview and the list of
 * its tiles, data/points-<place>/<n>.js, loaded as the map shows their
 * area) and draws them with MapLibre GL JS on a blank background;
 * OpenStreetMap raster tiles are an optional layer, off until the reader
 * turns them on, so the map makes no third-party request by itself.
 * Where MapLibre cannot start (no WebGL, script blocked) the static SVG
 * plots the generator drew stay in place of the map.
 *
 * No inline script anywhere: the page's Content-Security-Policy allows
 * scripts from the site itself only, and configuration comes in data-*
 * attributes of the map element. */
(function () {
  'use strict';
  var el = document.getElementById('map');
  var fallback = document.getElementById('map-fallback');
  var status = document.getElementById('map-status');
  var controls = document.getElementById('map-controls');
  if (!el || !fallback) return;

  function say(text) { if (status) status.textContent = text; }

  function useFallback(reason) {
    el.hidden = true;
    fallback.hidden = false;
    if (controls) controls.hidden = true;
    say('Interactive map unavailable (' + reason + '): showing a static plot of the positions instead.');
  }

  function hasWebGL() {
    try {
      var c = document.createElement('canvas');
      return !!(c.getContext('webgl2') || c.getContext('webgl'));
    } catch (e) {
      return false;
    }
  }

  var places = window.mapitPoints || [];
  var colors = {};
  try { colors = JSON.parse(el.getAttribute('data-split-colors') || '{}'); } catch (e) { colors = {}; }

  // Points come as integer 1e-5 degree steps, the first absolute and the
  // rest relative to the one before: a third of the size of plain JSON.
  function grow(b, x) {
    return b ? [Math.min(b[0], x[0]), Math.min(b[1], x[1]), Math.max(b[2], x[2]), Math.max(b[3], x[3])] : x.slice();
  }

  // Appends the points of a place's script or of one of its tiles.
  function addPoints(p, part, features) {
    var lon = 0, lat = 0, b = null;
    for (var i = 0; i < part.ids.length; i++) {
      lon += part.c[2 * i];
      lat += part.c[2 * i + 1];
      var x = lon / 1e5, y = lat / 1e5;
      b = grow(b, [x, y, x, y]);
      features.push({
        type: 'Feature',
        geometry: { type: 'Point', coordinates: [x, y] },
        properties: { split: p.splits[part.s[i]], id: part.ids[i], place: p.slug, name: p.place }
      });
    }
    return b;
  }

  function decode() {
    var features = [];
    var bounds = {};
    var all = null;
    places.forEach(function (p) {
      var b = addPoints(p, p, features);
      // A big place lists its tiles with their boxes: the place's extent
      // is known before any tile loads.
      (p.tiles || []).forEach(function (t) { b = grow(b, t.b.map(function (v) { return v / 1e5; })); });
      if (b) {
        bounds[p.slug] = b;
        all = grow(all, b);
      }
    });
    return { fc: { type: 'FeatureCollection', features: features }, bounds: bounds, all: all };
  }

  // Tiles of big places load as the map shows their area, while the
  // points they would add stay under this budget; zoomed further out, the
  // places' overview points stand for them.
  var TILE_BUDGET = 60000;
  var requested = {};
  function total() {
    return places.reduce(function (n, p) { return n + (p.total || p.ids.length); }, 0);
  }
  function shown(features) {
    return features.length + ' of ' + total() + ' images shown';
  }

  function fit(map, b) {
    if (!b) return;
    map.fitBounds([[b[0], b[1]], [b[2], b[3]]], { padding: 40, maxZoom: 17, animate: false });
  }

  if (typeof window.maplibregl === 'undefined') { useFallback('MapLibre GL JS did not load'); return; }
  if (!hasWebGL()) { useFallback('this browser has no WebGL'); return; }

  var data = decode();
  var tiles = el.getAttribute('data-tiles');
  var style = {
    version: 8,
    sources: {},
    layers: [{ id: 'background', type: 'background', paint: { 'background-color': '#f4f3ef' } }]
  };
  if (tiles) {
    style.sources.osm = {
      type: 'raster', tiles: [tiles], tileSize: 256, maxzoom: 19,
      attribution: el.getAttribute('data-tiles-attribution') || ''
    };
    style.layers.push({ id: 'osm', type: 'raster', source: 'osm', layout: { visibility: 'none' } });
  }

  var color = '#888888';
  var names = Object.keys(colors);
  if (names.length) {
    color = ['match', ['get', 'split']];
    names.forEach(function (n) { color.push(n, colors[n]); });
    color.push('#888888');
  }

  el.hidden = false;
  var map;
  try {
    map = new window.maplibregl.Map({
      container: el,
      style: style,
      center: [0, 0],
      zoom: 1,
      attributionControl: { compact: false }
    });
  } catch (e) {
    useFallback(e && e.message ? e.message : 'MapLibre could not start');
    return;
  }
  map.addControl(new window.maplibregl.NavigationControl({ showCompass: false }));
  // Without a handler MapLibre logs every error; tile failures (offline, a
  // blocked tile server) are reported in the page instead.
  map.on('error', function (e) {
    say('Map: ' + (e && e.error && e.error.message ? e.error.message : 'an error occurred'));
  });

  map.on('load', function () {
    map.addSource('images', {
      type: 'geojson',
      data: data.fc,
      attribution: 'Imagery © Mapillary contributors (CC BY-SA 4.0)'
    });
    map.addLayer({
      id: 'images',
      type: 'circle',
      source: 'images',
      paint: {
        'circle-color': color,
        'circle-radius': ['interpolate', ['linear'], ['zoom'], 10, 2, 16, 4, 19, 7],
        'circle-stroke-color': '#ffffff',
        'circle-stroke-width': ['interpolate', ['linear'], ['zoom'], 12, 0, 16, 1]
      }
    });
    fit(map, data.all);
    fallback.hidden = true;
    if (controls) controls.hidden = false;
    say(data.fc.features.length === total()
      ? data.fc.features.length + ' images. Click a point to open its page.'
      : shown(data.fc.features) + '; zoom in for the others. Click a point to open its page.');
    el.setAttribute('data-ready', 'true');
    loadTiles();
  });

  var bySlug = {};
  places.forEach(function (p) { bySlug[p.slug] = p; });

  // Tiles push themselves onto window.mapitTiles as they load.
  function drain() {
    var queue = window.mapitTiles || [];
    window.mapitTiles = [];
    queue.forEach(function (t) {
      var p = bySlug[t.slug];
      if (p) addPoints(p, t, data.fc.features);
    });
    var source = map.getSource('images');
    if (source) source.setData(data.fc);
    say(shown(data.fc.features) + '. Click a point to open its page.');
  }

  function loadTiles() {
    var v = map.getBounds();
    var view = [v.getWest(), v.getSouth(), v.getEast(), v.getNorth()];
    var wanted = [];
    var count = 0;
    places.forEach(function (p) {
      (p.tiles || []).forEach(function (t) {
        var b = t.b.map(function (x) { return x / 1e5; });
        if (b[2] < view[0] || b[0] > view[2] || b[3] < view[1] || b[1] > view[3]) return;
        wanted.push([p, t]);
        count += t.count;
      });
    });
    if (count > TILE_BUDGET) return;
    wanted.forEach(function (w) {
      var key = w[0].slug + '/' + w[1].n;
      if (requested[key]) return;
      requested[key] = true;
      var script = document.createElement('script');
      script.src = w[0].dir + w[1].n + '.js';
      script.onload = drain;
      script.onerror = function () { say('Map: could not load ' + script.src); };
      document.head.appendChild(script);
    });
  }
  map.on('moveend', loadTiles);

  map.on('click', 'images', function (e) {
    var f = e.features && e.features[0];
    if (!f) return;
    var p = f.properties;
    var box = document.createElement('div');
    var a = document.createElement('a');
    a.href = 'samples/' + encodeURIComponent(p.place) + '/' + encodeURIComponent(p.id) + '.html';
    a.textContent = p.id;
    box.appendChild(a);
    box.appendChild(document.createElement('br'));
    box.appendChild(document.createTextNode(p.name + ' · ' + p.split));
    new window.maplibregl.Popup().setLngLat(f.geometry.coordinates).setDOMContent(box).addTo(map);
  });
  map.on('mouseenter', 'images', function () { map.getCanvas().style.cursor = 'pointer'; });
  map.on('mouseleave', 'images', function () { map.getCanvas().style.cursor = ''; });

  if (controls) {
    var toggle = document.getElementById('osm-toggle');
    if (toggle) {
      toggle.addEventListener('change', function () {
        if (map.getLayer('osm')) map.setLayoutProperty('osm', 'visibility', toggle.checked ? 'visible' : 'none');
      });
    }
    Array.prototype.forEach.call(controls.querySelectorAll('button[data-place]'), function (b) {
      b.addEventListener('click', function () { fit(map, data.bounds[b.getAttribute('data-place')]); });
    });
    var allButton = document.getElementById('fit-all');
    if (allButton) allButton.addEventListener('click', function () { fit(map, data.all); });
  }
})();
