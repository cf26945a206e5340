fn main() {
    let ward = errand::world::Ward::load(std::path::Path::new("locations.yaml")).unwrap();
    let trays = errand::sim::trays_for(&ward, &errand::sim::Scenario::default(), 1).unwrap();
    let lib = ward.library.clone().unwrap();
    let t = trays
        .into_iter()
        .find(|t| t.location == "central_supply")
        .unwrap()
        .tray;
    let (img, truth, _) = errand::vision::scene::render(&lib, &t).unwrap();
    img.save("/tmp/tray1.png").unwrap();
    for i in &truth.instruments {
        if i.id.starts_with("needle") {
            println!("{:?}", i);
        }
    }
}
