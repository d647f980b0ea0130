
3"OsmSchema-V0.6*Sort.Type_then_ID‚osmium/1.15.0