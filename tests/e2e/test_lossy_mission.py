"""A lossy link that loses nothing: MAVSDK 4.1 (its native core, unmodified) uploads a mission through a UDP proxy
that drops exactly the first MISSION_ACK(ACCEPTED) going to it, the upload's final ACK.

MAVSDK never re-sends the last item when that ACK is lost; the vehicle sends the ACK again by itself
(autopilot/mavlink/mission_service.py), so the upload still succeeds. The second test is the control: with the
repeats turned off (MIS_ACK_RPT 0, from a parameter file) the same upload fails, so the first one shows the repeats,
not a proxy that dropped nothing. Timeouts are generous; nothing is timed.
"""

import asyncio
import json

import pytest

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.mission.mission import MissionAsync  # noqa: E402
from mavsdk.plugins.mission import MissionError, MissionPlan, MissionResult  # noqa: E402

from autopilot.common.mavlink_dialect import common as m  # noqa: E402
from sim.stack import SitlStack  # noqa: E402
from tests.support.lossy_proxy import LossyProxy  # noqa: E402
from tests.support.mavsdk_missions import grid_plan, same_mission  # noqa: E402

ITEMS = 20


def plan(n: int = ITEMS) -> MissionPlan:
    return grid_plan(n)


async def upload_with_the_final_ack_lost(proxy: LossyProxy, mission_plan: MissionPlan) -> MissionPlan:
    async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as sdk:
        await sdk.add_any_connection(proxy.client_url_mavsdk)
        system = await sdk.first_autopilot(timeout_s=30.0)
        assert system is not None
        mission = MissionAsync(system)
        proxy.drop_next_accepted_ack()
        await mission.upload_mission(mission_plan)
        return await mission.download_mission()


def dropped_acks(proxy: LossyProxy) -> list[tuple[str, int]]:
    return [(x.get_type(), x.type) for x in proxy.dropped_by_rule]


@pytest.mark.sitl(speed=2)
def test_an_upload_whose_final_ack_is_lost_still_succeeds(sitl):
    mission_plan = plan()
    with LossyProxy(sitl.vehicles[0].api_port) as proxy:
        down = asyncio.run(asyncio.wait_for(upload_with_the_final_ack_lost(proxy, mission_plan), 120))
    assert dropped_acks(proxy) == [("MISSION_ACK", m.MAV_MISSION_ACCEPTED)]
    assert same_mission(mission_plan, down)


def test_without_the_repeats_the_same_upload_fails(tmp_path):
    params = tmp_path / "params.json"
    params.write_text(json.dumps({"MIS_ACK_RPT": 0}))
    with SitlStack(speed=2, log_dir=tmp_path / "sitl", autopilot_args=("--params", str(params))) as stack:
        pids = stack.pids
        with LossyProxy(stack.vehicles[0].api_port) as proxy:
            with pytest.raises(MissionError) as failed:
                asyncio.run(asyncio.wait_for(upload_with_the_final_ack_lost(proxy, plan()), 120))
    assert failed.value.result == MissionResult.TIMEOUT
    assert dropped_acks(proxy) == [("MISSION_ACK", m.MAV_MISSION_ACCEPTED)]
    assert all(not _running(pid) for pid in pids)


def _running(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except OSError:
        return False
