//! Pins the wire contract: layout, type names, JSON round trips and schemas.
//! A failure here means the contract changed: bump `SCHEMA_VERSION` and update the pins.

use hemocosim_msgs::*;
use std::mem::{align_of, size_of};

fn sample_state() -> InterfaceState {
    InterfaceState {
        step: 42,
        time_s: 0.125,
        dt_s: 1e-4,
        q_in_m3_s: 1.5e-6,
        p_proximal_pa: 13_000.5,
        p_distal_pa: 12_000.25,
        iteration: 3,
        flags: flags::CONVERGED | flags::RESTORED,
    }
}

fn sample_response() -> LesionResponse {
    LesionResponse {
        step: 42,
        time_s: 0.125,
        iteration: 3,
        flags: flags::CONVERGED,
        p_proximal_pa: 13_000.5,
        dp_pa: 1_000.25,
        ddp_dq_pa_s_m3: 6.5e8,
        p_probe_pa: 11_990.0,
        wss_max_pa: 12.5,
        residual: 1e-10,
    }
}

fn sample_load() -> HeartLoad {
    HeartLoad {
        step: 12_345,
        time_s: 1.234_5,
        dt_s: 1e-4,
        p0_pa: 10_500.125,
        z_pa_s_m3: 1.6e7,
        iteration: 1,
        flags: flags::COMMIT | flags::CHECKPOINT,
    }
}

fn sample_output() -> HeartOutput {
    HeartOutput {
        step: 12_345,
        time_s: 1.234_5,
        q_av_m3_s: 4.5e-4,
        p_ao_pa: 17_700.5,
        p_lv_pa: 18_000.25,
        q_mv_m3_s: 0.0,
        v_lv_m3: 9.5e-5,
        iteration: 1,
        flags: 0,
    }
}

fn sample_header() -> RunHeader {
    RunHeader::now(RunId::new("run-01_x").unwrap(), Participant::Local2d, 7)
}

#[test]
fn layout_is_pinned() {
    assert_eq!(size_of::<InterfaceState>(), 56);
    assert_eq!(align_of::<InterfaceState>(), 8);
    assert_eq!(size_of::<LesionResponse>(), 72);
    assert_eq!(align_of::<LesionResponse>(), 8);
    assert_eq!(size_of::<RunId>(), 33);
    assert_eq!(size_of::<Participant>(), 4);
    assert_eq!(size_of::<RunHeader>(), 64);
    assert_eq!(align_of::<RunHeader>(), 8);
    assert_eq!(size_of::<CouplingIteration>(), 48);
    assert_eq!(size_of::<StepTiming>(), 32);
    assert_eq!(size_of::<HeartLoad>(), 48);
    assert_eq!(align_of::<HeartLoad>(), 8);
    assert_eq!(size_of::<HeartOutput>(), 64);
    assert_eq!(align_of::<HeartOutput>(), 8);
    assert_eq!(SCHEMA_VERSION, 2);
}

#[test]
fn type_names_are_stable_and_match_iceoryx2() {
    // SAFETY: `type_name` is unsafe only because iceoryx2 relies on it being unique; reading it is fine.
    unsafe {
        assert_eq!(InterfaceState::type_name(), "hemocosim::InterfaceState");
        assert_eq!(LesionResponse::type_name(), "hemocosim::LesionResponse");
        assert_eq!(RunHeader::type_name(), "hemocosim::RunHeader");
        assert_eq!(
            CouplingIteration::type_name(),
            "hemocosim::CouplingIteration"
        );
        assert_eq!(StepTiming::type_name(), "hemocosim::StepTiming");
        assert_eq!(HeartLoad::type_name(), "hemocosim::HeartLoad");
        assert_eq!(HeartOutput::type_name(), "hemocosim::HeartOutput");
        assert_eq!(HeartLoad::type_name(), HeartLoad::TYPE_NAME);
        assert_eq!(HeartOutput::type_name(), HeartOutput::TYPE_NAME);
        assert_eq!(InterfaceState::type_name(), InterfaceState::TYPE_NAME);
        assert_eq!(LesionResponse::type_name(), LesionResponse::TYPE_NAME);
        assert_eq!(RunHeader::type_name(), RunHeader::TYPE_NAME);
        assert_eq!(CouplingIteration::type_name(), CouplingIteration::TYPE_NAME);
        assert_eq!(StepTiming::type_name(), StepTiming::TYPE_NAME);
    }
}

fn round_trip<M: Message>(m: M) {
    let text = serde_json::to_string(&m).unwrap();
    let back: M = serde_json::from_str(&text).unwrap();
    assert_eq!(back, m, "round trip of {}: {text}", M::TYPE_NAME);
}

#[test]
fn json_round_trip_is_exact() {
    round_trip(sample_state());
    round_trip(sample_response());
    round_trip(sample_header());
    round_trip(CouplingIteration {
        step: 1,
        time_s: 1e-3,
        residual_q: 1.25e-7,
        residual_p: 3.5e-9,
        omega: 0.5,
        iteration: 2,
        flags: 0,
    });
    round_trip(StepTiming {
        step: 9,
        solve_ns: 1234,
        exchange_ns: 56,
        iterations: 1,
        participant: Participant::Net1d,
    });
    round_trip(sample_load());
    round_trip(sample_output());
    // f64 values that need all 17 significant digits survive too.
    let mut s = sample_state();
    s.q_in_m3_s = 0.1 + 0.2;
    s.p_distal_pa = f64::MIN_POSITIVE;
    round_trip(s);
}

#[test]
fn json_field_names_are_the_documented_ones() {
    let v = serde_json::to_value(sample_header()).unwrap();
    assert_eq!(v["participant"], "local2d");
    assert_eq!(v["run_id"], "run-01_x");
    assert_eq!(v["schema_version"], 2);
    let v = serde_json::to_value(sample_state()).unwrap();
    let keys: Vec<_> = v.as_object().unwrap().keys().cloned().collect();
    for k in [
        "step",
        "time_s",
        "dt_s",
        "q_in_m3_s",
        "p_proximal_pa",
        "p_distal_pa",
        "iteration",
        "flags",
    ] {
        assert!(keys.iter().any(|x| x == k), "missing {k} in {keys:?}");
    }
    let load = serde_json::to_value(sample_load()).unwrap();
    let output = serde_json::to_value(sample_output()).unwrap();
    for (v, k) in [
        (&load, "p0_pa"),
        (&load, "z_pa_s_m3"),
        (&load, "dt_s"),
        (&output, "q_av_m3_s"),
        (&output, "p_ao_pa"),
        (&output, "p_lv_pa"),
        (&output, "v_lv_m3"),
    ] {
        assert!(
            v.get(k).is_some_and(|x| x.is_number()),
            "missing {k} in {v}"
        );
    }
}

#[test]
fn bad_json_is_refused() {
    assert!(serde_json::from_str::<InterfaceState>(r#"{"step": 1}"#).is_err());
    let mut v = serde_json::to_value(sample_state()).unwrap();
    v["extra"] = 1.into();
    assert!(serde_json::from_value::<InterfaceState>(v).is_err());
    let mut v = serde_json::to_value(sample_header()).unwrap();
    v["run_id"] = "has space".into();
    let err = serde_json::from_value::<RunHeader>(v)
        .unwrap_err()
        .to_string();
    assert!(err.contains("run id"), "{err}");
}

#[test]
fn schemas_describe_every_field() {
    let all = all_schemas();
    assert_eq!(all.len(), 7);
    let topics: Vec<_> = all.iter().map(|(_, t, _)| *t).collect();
    assert_eq!(topics, Topic::ALL.to_vec(), "one type per topic");
    for (name, _, schema) in &all {
        assert_eq!(schema["type"], "object", "{name}");
        assert!(schema["$schema"].as_str().unwrap().contains("2020-12"));
        let props = schema["properties"].as_object().unwrap();
        let required = schema["required"].as_array().unwrap();
        assert_eq!(props.len(), required.len(), "{name}: every field required");
        for (k, p) in props {
            assert!(
                p.get("description").is_some() || p.get("$ref").is_some(),
                "{name}.{k} lacks a description"
            );
        }
    }
    let state = json_schema::<InterfaceState>();
    assert_eq!(state["properties"]["q_in_m3_s"]["type"], "number");
    assert_eq!(state["properties"]["step"]["type"], "integer");
}

#[test]
fn run_ids_and_topic_names() {
    assert!(RunId::new("").is_err());
    assert!(RunId::new(&"x".repeat(33)).is_err());
    assert!(RunId::new(&"x".repeat(32)).is_ok());
    assert_eq!(RunId::new("a/b"), Err(NameError::Character('/')));
    let id = RunId::new("t-123").unwrap();
    assert_eq!(id.as_str(), "t-123");
    let topics = Topics::new(&id);
    assert_eq!(topics.prefix(), "hemocosim/t-123");
    assert_eq!(topics.name(Topic::Interface), "hemocosim/t-123/interface");
    assert_eq!(topics.name(Topic::Response), "hemocosim/t-123/response");
    assert_eq!(topics.name(Topic::HeartLoad), "hemocosim/t-123/heart_load");
    assert_eq!(
        topics.name(Topic::HeartOutput),
        "hemocosim/t-123/heart_output"
    );
    // The heart link of a run has its own run id, and so its own names.
    let heart = id.heart_link().unwrap();
    assert_eq!(heart.as_str(), "t-123-heart");
    assert_ne!(Topics::new(&heart).prefix(), topics.prefix());
    assert!(RunId::new(&"x".repeat(26)).unwrap().heart_link().is_ok());
    let e = RunId::new(&"x".repeat(27))
        .unwrap()
        .heart_link()
        .unwrap_err();
    assert_eq!(e, NameError::HeartLink(27));
    assert!(e.to_string().contains("at most 26"), "{e}");
    let other = Topics::new(&RunId::new("t-124").unwrap());
    for t in Topic::ALL {
        assert_ne!(topics.name(t), other.name(t));
    }
}
