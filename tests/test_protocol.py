"""The experiments' protocol: the paper's values and this project's, named apart."""

import lasersim
import lasersim.boundaries
import lasersim.planners
from lasersim.planners import protocol as protocol_module
from lasersim.planners.protocol import PAPER_VALUES, PROJECT_VALUES, project_protocol


def test_every_protocol_value_is_labelled_the_papers_or_this_projects():
    document = project_protocol(0).to_json()
    paper, ours = set(document["values_from_the_paper"]), set(document["values_chosen_by_this_project"])
    assert paper == set(PAPER_VALUES) and ours == set(PROJECT_VALUES) and not paper & ours
    assert paper | ours == document.keys() - {"values_from_the_paper", "values_chosen_by_this_project"}
    # the paper's numbers (section III): 0.6 mm threshold, 0.5 mm low cost, 6 boundaries x 9 angles, 49 robots
    assert (document["eps_mm"], document["low_cost_mm"]) == (0.6, 0.5)
    counts = document["n_boundaries"], document["n_initial_angles_per_boundary"], document["n_point_robots"]
    assert counts == (6, 9, 49)


def test_project_values_are_not_named_the_papers():
    for module, old in ((lasersim, "paper_bowls"), (lasersim.boundaries, "paper_bowls"),
                        (lasersim.boundaries, "PAPER_BOWL_WIDTHS"), (lasersim.boundaries, "PAPER_BOWL_DEPTH"),
                        (lasersim.boundaries, "PAPER_BOWL_CENTER"), (lasersim.planners, "paper_protocol"),
                        (protocol_module, "paper_protocol")):
        assert not hasattr(module, old), f"{module.__name__}.{old}"
    assert lasersim.project_bowls is lasersim.boundaries.project_bowls
    assert lasersim.planners.project_protocol is project_protocol
    assert len(lasersim.boundaries.PROJECT_BOWL_WIDTHS) == len(lasersim.project_bowls()) == 6
