"""A plant with its own variable names (docs/fmu.md section 13): the paper's delayed map
Q(theta(t - D)) behind the input lambda_cmd and the output P, its parameters those of the
paper's plant (D, y_star, theta_star, H_star, theta_history, ...); and the same plant split
into two generators P_a = P_b = P/2 with a meter FMU that adds them up (y = P_a + P_b, an
output that depends on its inputs at the same instant)."""
from blocks import Diagram, Gain, Sum
from blocks.delayed_map import DelayedMap
from systems.params.scalar import MapPlant as PowerPlant


def _map(p: PowerPlant) -> DelayedMap:
    return DelayedMap(p.D, p.y_star, p.theta_star, p.H_star, theta_history=p.theta_history,
                      history=p.map_history, a=p.a, omega=p.omega)


def power_plant(p: PowerPlant) -> Diagram:
    """lambda_cmd -> delay D -> the quadratic map -> P."""
    d = Diagram("power")
    d.add("map", _map(p))
    d.expose_input("lambda_cmd", "map.theta", unit="1", description="the commanded tip-speed ratio")
    d.expose_output("P", "map.y", unit="1", description="the power P(t) = Q(lambda_cmd(t - D))")
    return d


def split_plant(p: PowerPlant) -> Diagram:
    """lambda_cmd -> the same map -> two generators of half the power each, P_a and P_b."""
    d = Diagram("split")
    d.add("map", _map(p))
    for g in ("P_a", "P_b"):
        d.add(g, Gain(0.5))
        d.connect("map.y", f"{g}.u")
        d.expose_output(g, f"{g}.y", unit="1", description=f"generator {g[-1]}'s power, P/2")
    d.expose_input("lambda_cmd", "map.theta", unit="1", description="the commanded tip-speed ratio")
    return d


def meter() -> Diagram:
    """y = P_a + P_b: the measured total power."""
    d = Diagram("meter")
    d.add("sum", Sum("++"))
    d.expose_input("P_a", "sum.u1", unit="1", description="generator a's power")
    d.expose_input("P_b", "sum.u2", unit="1", description="generator b's power")
    d.expose_output("y", "sum.y", unit="1", description="the total power")
    return d
