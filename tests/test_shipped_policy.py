"""The shipped policy: controller=resrl loads it by default on a fresh clone, and its sidecar is complete."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from micropush.control.policy_file import SHIPPED, load_policy, read_sidecar, resolve_policy

ROOT = Path(__file__).resolve().parent.parent


def test_default_resrl_policy_is_shipped_with_its_sidecar():
    path = resolve_policy("resrl_clover_a015_s0")
    assert path == SHIPPED / "resrl_clover_a015_s0" / "policy.pt" and path.stat().st_size < 1_000_000
    sidecar = json.loads(path.with_suffix(".json").read_text())
    assert sidecar["steps"] == 500_000 and sidecar["seed"] == 0
    assert sidecar["config"]["controller"]["alpha"] == 0.15 and sidecar["choices"]["curve"] == "clover"
    assert sidecar["commit"] and sidecar["final_eval"]["step"] == 500_000
    assert sidecar["test_eval"]["n"] == 20


def test_resrl_runs_on_its_defaults(tmp_path):
    p = subprocess.run([sys.executable, "-m", "micropush.run", "controller=resrl", "curve=clover", "eval.episodes=2",
                        "eval.progress=false", f"hydra.run.dir={tmp_path}"], capture_output=True, text=True,
                       cwd=ROOT, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    episodes = pd.read_csv(tmp_path / "episodes.csv")
    assert episodes["controller.policy"].iloc[0] == "resrl_clover_a015_s0" and len(episodes) == 2
    # seeds 0 and 1 are among the shipped policy's 20/20 test successes
    assert list(episodes.outcome) == ["success", "success"]


RECORDED_ACTIONS = {  # each shipped policy's actions on zeros, a ramp over its inputs and its negative
    "resrl_clover_a015_s0": [[0.3864697813987732, -0.3972184956073761], [0.9906848669052124, -0.9988527894020081],
                          [-0.0579250305891037, 1.0]],
    "stress_a030_s0": [[0.5351232886314392, -0.6336174011230469], [0.999998927116394, -0.030440039932727814],
                                 [-0.3408679664134979, 0.9999939799308777]],
    "stress_a030_s2": [[0.2122102677822113, 0.519538402557373], [-0.9235215783119202, 0.6892151832580566],
                                    [-0.6730525493621826, 0.9999987483024597]],
    "stress_a030_nogate_s0": [[0.1432689130306244, -0.6366034746170044],
                                        [0.9780722856521606, 0.3735896050930023],
                                        [0.3013455271720886, 0.9995211362838745]],
    "stress_a030_flowobs_s0": [[-0.3176441788673401, 0.15972812473773956],
                                         [-0.995619535446167, 0.7720507383346558], [-0.9659473896026611, 1.0]],
    "stress_a015_s0": [[0.11976669728755951, -0.6510911583900452], [-0.9830601215362549, -0.9868561029434204],
                                 [-0.997028648853302, -0.9998797178268433]],
    "stress_a030_fast_s0": [[0.23474694788455963, 0.790363073348999], [0.9860213994979858, -0.9816171526908875],
                                         [0.8555752635002136, 0.8242635130882263]],
    "stress_a030_fast_s1": [[-0.27869802713394165, 0.0771787241101265], [0.9490345120429993, -0.5159509181976318],
                                         [-0.962410032749176, 0.8771998286247253]],
    "stress_a015_fast_s0": [[0.30628299713134766, 0.3078256845474243], [-1.0, -0.9999386072158813], [0.7175036668777466, 0.2614070475101471]],
    "stress_a015_fast_s2": [[-0.4914875626564026, 0.7572812438011169], [0.9999542236328125, 1.0], [0.9999819397926331, 0.9999992251396179]],
    "stress_a030_nogate_fast_s0": [[0.1015058159828186, -0.43274614214897156], [-0.9807475209236145, 0.9767073392868042], [-0.9767158627510071, 0.9985059499740601]],
    "stress_a030_nogate_fast_s1": [[0.17142407596111298, -0.5365118384361267], [0.9946523904800415, 0.9998584389686584], [0.9985061883926392, 0.8494018316268921]],
    "stress_a015_fast_s1": [[0.8963952660560608, 0.01766919530928135], [-0.9999975562095642, -0.999975323677063], [0.9998640418052673, 0.835442066192627]],
    "stress_a030_fast_s2": [[0.37006068229675293, -0.5323920249938965], [-0.999977707862854, 0.7599290013313293],
                                         [0.1316581666469574, 1.0]],
    "resrl_clover_a005_fast_s0": [[-0.049966685473918915, 0.46013370156288147], [0.16071265935897827, -0.9914031028747559],
                                 [0.8442874550819397, 0.5282082557678223]],
    "resrl_clover_a015_fast_s0": [[0.7062296867370605, -0.6501659750938416], [-0.9993717074394226, -0.9999948143959045],
                                 [0.6350310444831848, -0.9511609077453613]],
    "resrl_clover_a030_fast_s0": [[-0.39134466648101807, 0.3162926435470581], [-0.51258385181427, 0.9987979531288147],
                                 [0.8810563683509827, 0.9994158148765564]],
    "resrl_clover_a015_fast_s1": [[0.012933289632201195, 0.402158260345459], [0.27752795815467834, -0.8119788765907288],
                                 [-0.9952408671379089, 0.9992335438728333]],
    "resrl_clover_a030_fast_s1": [[0.3295377492904663, 0.2505536377429962], [-0.9897422790527344, 0.9999866485595703],
                                 [0.7411359548568726, 0.36341148614883423]],
    "resrl_clover_a005_fast_s1": [[-0.30152803659439087, 0.8621243238449097], [0.9994910955429077, -0.9995263814926147], [-0.41841596364974976, -0.9585158228874207]],
    "resrl_clover_a015_fast_s2": [[-0.4397220015525818, 0.06238073483109474], [0.6639449000358582, 0.999974250793457], [-0.9917181730270386, 0.8508822917938232]],
    "resrl_clover_a030_fast_s2": [[-0.5158317685127258, 0.8148529529571533], [-0.9733216166496277, 0.3423628807067871], [0.3137660622596741, 0.9999866485595703]],
    "resrl_clover_a005_fast_s2": [[0.6523985266685486, 0.356257826089859], [0.9979711174964905, 0.7730787396430969], [0.0013106169644743204, 0.999998152256012]],
    "stress_a030_nogate_fast_s2": [[0.3929953873157501, -0.41456636786460876], [-0.9999895095825195, 0.9999993443489075], [0.9702152609825134, -0.5105229616165161]],
    "stress_a030_flowobs_fast_s0": [[0.4057542085647583, -0.14146308600902557], [-0.9999645352363586, 0.45565903186798096], [0.8565958142280579, 0.99568110704422]],
    "stress_a030_flowobs_fast_s1": [[0.003883986733853817, -0.0253067035228014], [-0.9532012343406677, 0.999581515789032], [0.9970732927322388, 0.9976709485054016]],
    "stress_a030_flowobs_fast_s2": [[0.11777970939874649, 0.12900057435035706], [-0.9996591806411743, -0.9112193584442139], [0.9862816333770752, 0.9737236499786377]],
    "stress_a030_tuned_lean_s0": [[-0.11699135601520538, 0.6263308525085449], [-0.9998999834060669, -0.7620877623558044], [0.9999992251396179, -0.9999960660934448]],
    "stress_a030_tuned_lean_s1": [[-0.5143146514892578, 0.2653786540031433], [-0.9999494552612305, -0.9930620193481445], [0.4141494333744049, -0.9988716840744019]],
    "stress_a030_tuned_lean_s2": [[0.4237271547317505, -0.17373602092266083], [0.8812496662139893, 0.9672901034355164], [0.753428041934967, 0.9989664554595947]],
    "stress_a030_flowobs_tuned_lean_s0": [[0.4879651367664337, 0.21349546313285828], [-0.8412399888038635, -0.9988215565681458], [0.990013062953949, 0.6766205430030823]],
    "stress_a030_flowobs_tuned_lean_s1": [[-0.4962542653083801, 0.5068442821502686], [0.9974492192268372, 0.6408056020736694], [-0.6230396628379822, 0.9999828338623047]],
    "stress_a030_flowobs_tuned_lean_s2": [[0.36162057518959045, 0.5362802743911743], [-0.9936854243278503, -0.5152943134307861], [0.9970895051956177, 0.9997948408126831]],
    "stress_a030_lean_s0": [[-0.613876223564148, -0.7326065897941589], [-0.9938923120498657, 0.8820818066596985], [-0.9549545645713806, -0.0029642703011631966]],
    "stress_a030_lean_s1": [[-0.29225239157676697, 0.30277660489082336], [-1.0, -0.9999455213546753], [1.0, -0.20908138155937195]],
    "stress_a030_lean_s2": [[-0.08712591230869293, 0.764456570148468], [-0.9999999403953552, 0.9995983242988586], [0.9297768473625183, 0.9901061058044434]],
    "rig_residual_s0": [[0.7699680924415588, -0.2362605333328247], [-0.5881686210632324, -0.9999938607215881], [-0.995097815990448, -0.9995757937431335]],
    "rig_residual_s1": [[-0.5400096774101257, 0.03282097354531288], [0.9999793767929077, -0.9918062686920166], [0.3621217906475067, 0.6552363038063049]],
    "rig_residual_s2": [[0.19187042117118835, -0.6073827743530273], [0.2763882577419281, 0.9960535764694214], [0.4461498558521271, 0.9999397397041321]],
}


@pytest.mark.parametrize("name", sorted(RECORDED_ACTIONS))
def test_shipped_policy_actions_on_fixed_observations_are_the_recorded_ones(name):
    policy = load_policy(resolve_policy(name))
    n = len(policy.obs_mean)  # 16, or 17 for the policy that sees the flow
    ramp = torch.tensor(np.linspace(-0.05, 0.05, n), dtype=torch.float32)
    got = [policy(x).numpy() for x in (torch.zeros(n), ramp, -ramp)]
    # float32 sums over 256 hidden units come out in another order on another CPU's kernels: an
    # AVX-512 Xeon gave -0.0579264 for the recorded -0.0579250 (1.4e-6), while scaling any one of
    # the a015 policy's weight or bias tensors by 1.001 moves an action by 3e-5 to 4e-3
    for g, w in zip(got, RECORDED_ACTIONS[name]):
        assert g == pytest.approx(w, abs=1e-5)


def test_the_main_job_is_resrl_mpc_on_clover():
    from hydra import compose, initialize_config_dir

    from micropush.config import CONF_DIR
    from micropush.schema import register

    register()  # the schemas, as the entry point registers them (this test may run first)
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(config_name="config", return_hydra_config=True)
    assert cfg.hydra.runtime.choices.controller == "resrl" and cfg.hydra.runtime.choices.curve == "clover"
    assert cfg.controller.policy == "resrl_clover_a015_s0" and cfg.controller.alpha == 0.15


STRESS = "stress_a030_s0"
# every stress training shipped so far (make ship-stress-policy), by the name its contender runs
SHIPPED_STRESS = sorted(n for n in (p.parent.name for p in SHIPPED.glob("*/policy.pt")) if n.startswith("stress_"))


def test_every_shipped_stress_policy_is_recorded():
    assert STRESS in SHIPPED_STRESS and set(SHIPPED_STRESS) <= set(RECORDED_ACTIONS)


@pytest.mark.parametrize("name", SHIPPED_STRESS)
def test_a_stress_trained_policy_is_shipped_finished_with_its_training_record(name):
    path = resolve_policy(name)
    assert path == SHIPPED / name / "policy.pt" and path.stat().st_size < 1_000_000
    sidecar = read_sidecar(path)
    # finished: 5e5 steps (train=sac, fast) or 2e5 (train=lean)
    assert sidecar["steps"] == sidecar["config"]["train"]["total_steps"] in (200_000, 500_000)
    ctl = sidecar["config"]["controller"]
    if name == STRESS:
        assert sidecar["seed"] == 0 and ctl["alpha"] == 0.3 and ctl["gate"] is True and ctl["observe_flow"] is False
    # trained under the randomised flow of experiment=stress_training, validated on seeds 1000+
    assert sidecar["config"]["train"]["randomize"]["flow_scale"] == [1.0, 2.5]
    train = sidecar["config"]["train"]  # validated from seed 1000 (the paired validation's key, or the older one)
    assert (train["validation"]["seed"] if "validation" in train else train["eval_seed"]) >= 1000
    assert sidecar["commit"] and sidecar["final_eval"]["step"] == sidecar["steps"] and sidecar["test_eval"]["n"] == 20
    assert sidecar["wall_s"] > 0 and sidecar["segments"]
    load_policy(path)  # weights only


def test_the_stress_trained_policy_runs_by_name_and_refuses_another_alpha(tmp_path):
    base = [sys.executable, "-m", "micropush.run", "controller=resrl", f"controller.policy={STRESS}", "eval.episodes=1",
            "eval.progress=false", f"hydra.run.dir={tmp_path}"]
    p = subprocess.run(base + ["controller.alpha=0.3"], capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    episodes = pd.read_csv(tmp_path / "episodes.csv")
    assert episodes["controller.policy"].iloc[0] == STRESS and episodes["policy.steps"].iloc[0] == 500_000
    p = subprocess.run(base, capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert p.returncode != 0 and "controller.alpha=0.15 is not allowed" in p.stderr and "alpha=0.3" in p.stderr
