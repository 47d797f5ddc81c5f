"""The Meshcat replay: the camera frames and follows the team; the quadrotors' looks."""
import numpy as np
import pytest
from pydrake.geometry import Cylinder, Role
from pydrake.systems.analysis import Simulator

from stcpf_drake import load_scenario
from stcpf_drake.builder import build_diagram
from stcpf_drake.physics.cables import FloatingBodyIndex
from stcpf_drake.physics.plant import initial_positions
from stcpf_drake.scenario import ScenarioError
from stcpf_drake.visualization.replay import CAMERA, CameraFollower, camera_geometry


class RecordingStub:
    """Stands for Meshcat: keeps what the camera system records."""

    def __init__(self):
        self.frames = []

    def SetProperty(self, path, name, value, time):
        self.frames.append((path, name, np.array(value), time))


def world(y_up):
    x, z, minus_y = y_up
    return np.array([x, -minus_y, z])


def test_the_camera_keeps_the_team_in_the_centre_of_the_view_at_a_fixed_distance():
    # Three UAVs and a payload at known positions; the state vector holds each floating
    # body's [qw qx qy qz x y z].
    uavs = [np.array([10.0, -5.0, 30.0]), np.array([4.0, -9.0, 31.0]),
            np.array([12.0, -14.0, 29.0])]
    payload = np.array([9.0, -9.0, 16.0])
    bodies = [FloatingBodyIndex(7 * i, 6 * i) for i in range(4)]
    state = np.zeros(7 * 4 + 6 * 4)
    for body, p in zip(bodies, uavs + [payload]):
        state[body.q] = 1.0
        state[body.q + 4:body.q + 7] = p
    target, distance = np.array([0.0, -30.0, 0.0]), 17.5
    stub = RecordingStub()
    camera = CameraFollower(stub, bodies[:3], bodies[3], target, distance, len(state))
    context = camera.CreateDefaultContext()
    camera.get_input_port().FixValue(context, state)
    Simulator(camera, context).AdvanceTo(0.1)
    assert [f[3] for f in stub.frames] == pytest.approx([0.0, 1 / 30, 2 / 30, 3 / 30])
    followed = 0.5 * (np.mean(uavs, axis=0) + payload)
    for path, name, eye, _ in stub.frames:
        assert (path, name) == (CAMERA, "position")
        eye = world(eye)
        to_followed, to_target = followed - eye, target - eye
        assert np.linalg.norm(to_followed) == pytest.approx(distance)
        cosine = to_followed @ to_target / np.linalg.norm(to_followed) / np.linalg.norm(to_target)
        assert cosine == pytest.approx(1.0, abs=1e-12)        # seen in the centre
        assert eye[2] > followed[2]                             # from above


def test_the_start_view_frames_the_formation_and_the_payload():
    transport = load_scenario("paper_experiment").transport
    followed, target, distance = camera_geometry(transport)
    uavs, payload = initial_positions(transport)
    eye = followed + distance * (followed - target) / np.linalg.norm(followed - target)
    axis = (target - eye) / np.linalg.norm(target - eye)
    for p in uavs + [payload]:        # all within Meshcat's 75 degree field of view
        ray = (p - eye) / np.linalg.norm(p - eye)
        assert np.degrees(np.arccos(ray @ axis)) < 0.5 * 75 * 0.8
        assert np.linalg.norm(p - eye) < 30.0


@pytest.mark.parametrize("camera, systems", [("follow", 1), ("fixed", 0)])
def test_replay_camera_key(camera, systems):
    from stcpf_drake.visualization import make_meshcat
    scenario = load_scenario("paper_experiment", overrides={
        "transport.meshcat": "true", "transport.replay_camera": camera})
    diagram = build_diagram(scenario, make_meshcat())
    assert int(diagram.HasSubsystemNamed("replay_camera")) == systems


def test_an_unknown_replay_camera_is_refused_with_the_allowed_names():
    with pytest.raises(ScenarioError, match=r"transport.replay_camera.*follow, fixed"):
        load_scenario("paper_experiment", overrides={"transport.replay_camera": "orbit"})


def test_the_rotor_discs_leave_a_gap_and_the_arms_are_round():
    scenario = load_scenario("paper_experiment")
    diagram = build_diagram(scenario)
    plant = diagram.GetSubsystemByName("plant")
    inspector = diagram.GetSubsystemByName("scene_graph").model_inspector()
    body = plant.GetBodyByName("body", plant.GetModelInstanceByName("uav1"))
    shapes = {}
    for g in inspector.GetGeometries(plant.GetBodyFrameIdOrThrow(body.index()), Role.kIllustration):
        shapes[inspector.GetName(g).split("::")[-1]] = (inspector.GetShape(g),
                                                        inspector.GetPoseInFrame(g))
    rotors = [shapes[f"rotor{k}"] for k in range(4)]
    for k in range(4):
        shape, pose = rotors[k]
        other_shape, other = rotors[(k + 1) % 4]
        gap = np.linalg.norm(pose.translation() - other.translation()) \
            - shape.radius() - other_shape.radius()
        assert gap > 0.01
        arm, X = shapes[f"arm{k}"]
        assert isinstance(arm, Cylinder) and arm.radius() < 0.03
        # the arm runs from the body's centre to its motor
        tip = X.translation() + X.rotation().col(2) * arm.length() / 2
        np.testing.assert_allclose(tip, pose.translation() - [0, 0, 0.06], atol=1e-12)
    assert "core" in shapes
