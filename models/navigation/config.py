"""Every hyper-parameter of the pose-state-observation agent, in one frozen dataclass.

The defaults are the paper's agent as its authors' code runs it (``docs/paper_agent.md``);
``NavigationConfig()`` is ``PAPER``. Every departure from it is a field here (:data:`SWITCHES`), so that the
paper's configuration always exists and each improvement is measured beside it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

INFERENCE_METHODS = ("fpi", "mmp")
PLANNERS = ("policies", "tree", "viterbi", "random")
UNLEARNT_MOVES = ("uniform", "self-loop")


@dataclass(frozen=True)
class NavigationConfig:
    """Hyper-parameters of :class:`~models.navigation.agent.NavigationAgent`.

    Learning rates (Dirichlet counts added per step; experienced transitions are learnt more strongly than
    imagined ones):

    Attributes:
        lr_move: experienced move, previous state -> current state (10).
        lr_move_reverse: the reverse of an experienced move, when the state changed (7).
        lr_wall: self-loop of a blocked move at the current room, every visit (10).
        lr_imagined: imagined move, current state -> a state created for an unvisited pose (5).
        lr_imagined_reverse: the reverse of an imagined move (3).
        lr_observation: colour counts, ``pA += lr * onehot(o) (x) q(s)`` (1).
        transition_prior: with ``sparse_transitions``, the Dirichlet count put on the self-loop of every move
            of a new state, so that a learnt move keeps this much doubt (1). State inference and scoring use
            ``B_s`` with it.
        unlearnt_moves: with ``sparse_transitions``, what a move of which nothing is learnt or imagined (its
            column holds only the ``transition_prior``) leads to when the agent plans: ``"uniform"``, any
            state the plan can reach, as the authors' dense ``pB`` has it, so that a path into unknown space
            spreads the predicted belief; or ``"self-loop"``, the same room, as good as blocked.
            ``"uniform"`` learns the structure about twice as fast with the paper's scoring.
        colour_prior: with ``accumulate_colour_counts``, the Dirichlet count per colour of a new state's colour
            column (uniform: the agent knows where the room is, not what it looks like); also given to new
            colours in unvisited states. Small, so that one visit makes the colour nearly certain (0.01).
        imagine_known_links: also imagine (at ``lr_imagined``, once per state and move) an open move whose
            target pose already has a state. The authors imagine only moves to poses never indexed; an edge
            between two known poses is then learnt by walking it (False, ``PAPER``).

    The switches below are the ways in which our agent departs from the authors' (``docs/paper_agent.md``
    states each of their rules). ``False`` is the authors' rule (``PAPER``); ``IMPROVED`` turns them all on.

    Attributes:
        sparse_transitions: ``B_s`` holds only what was learnt or imagined, plus ``transition_prior`` counts
            on the self-loop of each move of a new state, so memory is linear in the states; the planner
            treats a move of which nothing is known as ``unlearnt_moves`` says. False (the authors'): every
            entry of ``pB`` holds a uniform concentration ``1/N`` (``N`` the number of states when the later of
            its two states was added), so a move nothing is known of spreads its prediction over every
            state, in inference, planning and scoring alike; it is kept implicit (no dense table).
        accumulate_colour_counts: ``A_o`` is a true Dirichlet posterior: counts accumulate (``lr_observation``
            once per step), colour outcomes are numbered in order of first sight, a new state's colour column
            holds ``colour_prior`` counts. False (the authors'): ``pA`` is reset to ``A`` before every update
            and learnt twice at rate 1 (a moving average that moves a believed state's column 2/3 of the way to
            the colour seen), outcome rows are colour values (``max(2, largest colour + 1)`` rows), a new row
            gives every old state ``1/(2 rows)``, and a new state's column is uniform.
        certain_pose: ``A_p`` is certain, each state on the pose it was created at, and the state posterior
            floors each modality's likelihood on its own (``ln(A_o[o] + 1e-16) + ln(A_p[p] + 1e-16)``).
            False (the authors'): ``A_p`` is learnt like ``A_o`` (moving average, twice per step); a new pose
            row gives every existing state ``1/(2 poses)``, so a state keeps some likelihood for poses indexed
            after it; the posterior floors the joint likelihood, ``ln(A_o[o] A_p[p] + 1e-16)``.
        imagine_at_start: the first observation already learns the walls of the start room and imagines its
            neighbours. False (the authors'): the model starts with the start state and one blank state
            (taken by the first room entered), and learns and imagines from the first move on.
        mmp_shared_window: with ``inference="mmp"``, one MMP over the window of past steps, shared by every
            policy (pymdp JAX's parallel scheme, ``models.pomdp.inference.marginal_message_passing``), and
            the policy posterior from expected free energy alone. False (the authors'): pymdp legacy's
            sequential MMP solved for every policy over the past window and the policy's own future actions
            (``sequential_message_passing``), the belief the average over policies, each policy's free energy
            subtracted from its score (``q(pi) = softmax(gamma G - F)``), the window's first prior the
            policy-averaged first belief of the last window (pymdp legacy's ``latest_belief``). No effect with
            fixed-point inference.
        kidnap_detection: each step first asks where the agent is (colour, doors, a displacement prior of
            weight ``displacement_weight``; `models.navigation.localisation`) and stops learning while lost.
            False (the authors'): the posterior from colour, pose and ``B`` is always learnt from, and the pose
            is reset to the believed state's pose whenever the belief is confident.

    State inference:

    Attributes:
        inference: ``"fpi"`` (one-step fixed point, exact for one factor) or ``"mmp"`` (marginal message
            passing over the last ``mmp_window`` steps).
        mmp_window: steps of the MMP window (6).
        mmp_iterations: MMP iterations (6, the authors'; the shared window stops earlier once converged).
        mmp_first_iterations: per-policy MMP iterations of the very first inference (10: the authors' code
            infers the start state before it applies its own settings, with pymdp's default).
        mmp_tau: MMP step size in log space (0.25, pymdp's default).
        support_floor: posterior entries below this are set to 0 (and the rest renormalised), so that
            learning touches only the states the belief is really on (0, the authors'; ``IMPROVED``: 1e-9).
        confidence_margin: the belief is confident when its two largest entries differ by at least this
            (0.7); only then is the pose set from the belief and the model updated.
        relocalise_margin: without ``kidnap_detection``, while the agent has no pose (it started lost on a
            saved map), the margin at which its pose is set from the belief and learning resumes (0.5, the
            authors').

    Confidence and kidnapping, with ``kidnap_detection`` (beyond the authors' code, which never implements
    it; see `models.navigation.localisation`):

    Attributes:
        displacement_weight: prior probability, each step, that the agent was carried to a room it knows
            rather than where its last action took it: the state prior is ``(1 - this)`` times the
            dead-reckoned prediction plus ``this`` spread evenly over the visited states. With 0 a
            kidnapping is noticed only when the colour seen has probability exactly 0 at the dead-reckoned
            state (pymdp's log floor then leaves the evidence to decide). The default (5e-3) is small enough
            that ``IMPROVED`` never loses confidence without a kidnapping in the paper's worlds (the
            ablation: it and the same config without ``kidnap_detection`` give the same runs); and large
            enough that
            being carried into a visited room of another colour or other doors than the dead-reckoned
            room, itself visited, is noticed (on grid_3x3 and grid_4x4, every such kidnapping tried).
        displacement_filter: carry the hypothesis of a displacement over the steps
            (`models.navigation.displacement`): the posterior odds of every offset between the dead-reckoned
            frame and the true one, the onset summed over, from the colours of the rooms recorded before it
            (the doors only count against an offset). When one offset's posterior beats every other
            hypothesis (no displacement included) by ``confidence_margin`` and the room it puts the agent in
            was recorded before the onset, or when the one-step rule re-localises the agent (a displacement
            by the difference), the agent is set back to before the first step by which the displacement may
            have happened (a snapshot, then the steps up to it replayed: what it learnt since is undone),
            re-localised, and places the steps since in no room of its map. Being carried into a visited room
            while the dead-reckoned room is a new one (the usual case while exploring) is noticed within a
            few steps instead of not at all. Needs ``kidnap_detection`` and ``certain_pose``; not with
            ``pose_tracking`` (a slip changes the offset). False (the authors', who never notice a
            displacement).
        displacement_filter_weight: the filter's prior probability, each step, of a displacement (1e-6):
            under no displacement its odds are a supermartingale, so a false alarm (odds 5.7 to 1 for one
            offset) comes about at most once in ``5.7 / this`` steps; detection needs about ``log16(5.7 rooms
            / this)`` steps in known rooms of 16 colours.
        displacement_filter_recent: a room first visited within this many steps (10) counts, for the filter's
            odds, as learnt after any onset (in the displaced frame).
        door_noise: probability that the door sense misreads one door, in the evidence the doors give
            about the state (0.05). It bounds how strongly one door mask can contradict a state.

    The pose as a hidden variable, for worlds whose moves slip and whose senses err (`envs.uncertainty`;
    beyond the paper, and off in ``IMPROVED``, whose noiseless runs it would change; ``ROBUST`` turns it on):

    Attributes:
        pose_tracking: the pose of each step of a window of recent steps is inferred jointly from the
            actions, the ``moved`` signal, the colours and the doors, the map's unknowns integrated out
            (`models.navigation.pose_tracking`), instead of dead reckoning; when a later step makes an
            earlier one's most probable pose change, the model is set back to before that step and the
            steps since are learnt again at their revised poses. A move that did not move the agent is a
            slip, not a wall (with the door sense). Needs ``kidnap_detection`` and ``certain_pose``.
        pose_window: the longest window (24): a step leaves it once every trajectory kept agrees on its
            pose, or when the window is longer than this.
        slip: the probability the agent assumes that a move is replaced by STAY or another open move (0).
        colour_noise: the probability the agent assumes that the colour seen is another one; the colour
            evidence is ``(1 - this) A_o + this / C`` (0).
        max_slips: the most slips one trajectory of the window may hold (2).
        door_forgetting: with the door sense, when a door is seen shut where ``B`` believes the move leaves
            the room, or open where it believes a wall, that move's counts are multiplied by this before
            the step's learning (a volatility on the Dirichlet counts, so that a door that closes or opens,
            `envs.uncertainty` ``changes``, is unlearnt); a door seen open again is imagined again. 1: never
            (the authors', ``IMPROVED``); ``ROBUST``: 0.1.

    Planning:

    Attributes:
        planner: ``"policies"`` (the paper's 145 policies of length ``lookahead``), ``"tree"`` (tree
            search to depth ``lookahead``), ``"viterbi"`` (max-product, the shortest most probable path on
            the learnt and imagined transitions, `planners.viterbi`: to the rooms of the goal colour in goal
            mode, else to the unvisited states; see `models.navigation.agent`) or ``"random"``.
        lookahead: policy length / search depth (6).
        gamma: policy precision, ``q(pi) = softmax(gamma * neg_efe)`` (16).
        alpha: action precision, ``P(a) ~ q(a) ** alpha`` over the allowed actions (16).
        tree_node_budget: beliefs the tree search may predict per step (2048).
        viterbi_max_steps: the longest path the ``"viterbi"`` planner tries (40, longer than any shortest
            path in the paper's worlds).
        tree_prune_margin: nats of ``neg_efe`` below the best of its level at which a branch is not
            expanded (4).
        use_param_info_gain: score the novelty of the colour counts ``pA`` too (off, as the paper).
        goal_colour: ``None`` explores (information gain, no utility); a colour switches to goal mode:
            utility on that colour, information gain (of states and of parameters) off, done when the
            agent chooses STAY in a room of it.
        goal_preference: log-preference of the goal colour over the others, ``C[goal] = this`` (1, the
            authors': their ``C`` is one-hot on the goal colour; ``IMPROVED``: 4, a sharper preference).
        settle_on_goal: in goal mode, the agent STAYs (and is done) as soon as the colour it sees is the goal
            colour, whether it knows where it is or not, without planning: the goal is a colour, and once it
            is seen no policy can do better than keep it. The paper's rules do not settle where rooms of the
            goal colour adjoin: the utility, on the colour alone, scores a move into another room of that
            colour as high as staying; the action marginal sums ``q(pi)`` over the 36 policies that start
            with each move against the one all-STAY policy, and ``alpha`` sharpens the sum, so the move wins
            even where all-STAY scores best; and while lost (started on a saved map) the agent plans by
            information gain alone and walks out of a goal room to re-localise (traced in
            ``docs/paper_agent.md``, section 3). False (the authors': done only when the plan chooses STAY in
            a goal room; ``IMPROVED``: True).
        goal_search: in goal mode, with the ``"policies"`` planner and a pose, while the map knows no room of
            the goal colour (no state's most probable colour is it), the step is ``seek_frontier``'s: the
            first move of a shortest path to the nearest unvisited state. Without it the utility has nothing
            to go on until a goal room is known (with ``accumulate_colour_counts`` an unseen colour has no
            outcome, so ``C`` is flat) and the policies wander (``benchmarks/goal_settle.py``: 49.1 steps
            from scratch on grid_4x4 without it, 11.9 with it, for a shortest path of 3.9). False (the
            authors'; ``IMPROVED``: True).
        seek_frontier: with the ``"policies"`` planner, in exploration, while the agent has a pose, the step is
            the first move of a shortest path on the learnt graph to the nearest unvisited state, among the
            nearest the one with the fewest
            neighbouring poses not yet visited (`planners.frontier`, `models.navigation.planning.FrontierView`);
            the expected-free-energy planner plans only when no unvisited state is reachable and while lost.
            The policies' information gain never falls to zero in a visited region (every imagined door not
            yet walked keeps some), so beyond the ``lookahead`` the agent wandered, and within it the policies
            ran into unknown space, leaving single rooms behind that cost a trip back later: on
            ``random_world(50, 50, 16)`` it took 1.97x the oracle, with this about 1.0x (False, the authors').
        lost_view_limit: while lost, the plan is made from the belief's most probable states only, as many as
            keep the states a plan can reach at most this many (`models.navigation.planning.capped_belief`),
            so that a lost step costs what that view costs, not the whole visited map; 0: the whole belief
            (the authors'; ``IMPROVED``: 256).

    Senses:

    Attributes:
        door_sense: walls from the door sense (the paper, True), or learnt by bumping (False): a tried
            move that did not move the agent teaches the wall.
    """

    lr_move: float = 10.0
    lr_move_reverse: float = 7.0
    lr_wall: float = 10.0
    lr_imagined: float = 5.0
    lr_imagined_reverse: float = 3.0
    lr_observation: float = 1.0
    transition_prior: float = 1.0
    colour_prior: float = 0.01
    imagine_known_links: bool = False
    unlearnt_moves: str = "uniform"
    sparse_transitions: bool = False
    accumulate_colour_counts: bool = False
    certain_pose: bool = False
    imagine_at_start: bool = False
    kidnap_detection: bool = False
    mmp_shared_window: bool = False

    inference: str = "fpi"
    mmp_window: int = 6
    mmp_iterations: int = 6
    mmp_first_iterations: int = 10
    mmp_tau: float = 0.25
    support_floor: float = 0.0
    confidence_margin: float = 0.7
    relocalise_margin: float = 0.5
    displacement_weight: float = 5e-3
    displacement_filter: bool = False
    displacement_filter_weight: float = 1e-6
    displacement_filter_recent: int = 10
    door_noise: float = 0.05
    pose_tracking: bool = False
    pose_window: int = 24
    slip: float = 0.0
    colour_noise: float = 0.0
    max_slips: int = 2
    door_forgetting: float = 1.0

    planner: str = "policies"
    lookahead: int = 6
    gamma: float = 16.0
    alpha: float = 16.0
    tree_node_budget: int = 2048
    tree_prune_margin: float = 4.0
    viterbi_max_steps: int = 40
    use_param_info_gain: bool = False
    goal_colour: int | None = None
    goal_preference: float = 1.0
    settle_on_goal: bool = False
    goal_search: bool = False

    door_sense: bool = True
    seek_frontier: bool = False
    lost_view_limit: int = 0

    def __post_init__(self):
        for name in ("lr_move", "lr_move_reverse", "lr_wall", "lr_imagined", "lr_imagined_reverse",
                     "lr_observation", "colour_prior", "gamma", "alpha", "tree_prune_margin",
                     "transition_prior", "mmp_tau"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and value > 0 and value < float("inf")):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if self.inference not in INFERENCE_METHODS:
            raise ValueError(f"inference must be one of {INFERENCE_METHODS}, got {self.inference!r}")
        if self.unlearnt_moves not in UNLEARNT_MOVES:
            raise ValueError(f"unlearnt_moves must be one of {UNLEARNT_MOVES}, got {self.unlearnt_moves!r}")
        if isinstance(self.lost_view_limit, bool) or not isinstance(self.lost_view_limit, int) \
                or self.lost_view_limit < 0:
            raise ValueError(f"lost_view_limit must be an int >= 0, got {self.lost_view_limit!r}")
        if self.planner not in PLANNERS:
            raise ValueError(f"planner must be one of {PLANNERS}, got {self.planner!r}")
        for name in ("imagine_known_links", "sparse_transitions", "accumulate_colour_counts", "certain_pose",
                     "imagine_at_start", "kidnap_detection", "mmp_shared_window", "use_param_info_gain",
                     "door_sense", "pose_tracking", "seek_frontier", "displacement_filter", "settle_on_goal",
                     "goal_search"):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"{name} must be a bool, got {getattr(self, name)!r}")
        for name in ("mmp_window", "mmp_iterations", "mmp_first_iterations", "lookahead", "tree_node_budget",
                     "viterbi_max_steps", "pose_window"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an int >= 1, got {value!r}")
        if self.tree_node_budget < self.lookahead:
            raise ValueError(f"tree_node_budget ({self.tree_node_budget}) must be >= lookahead ({self.lookahead})")
        if not 0 <= self.support_floor < 1:
            raise ValueError(f"support_floor must be in [0, 1), got {self.support_floor!r}")
        for name in ("confidence_margin", "relocalise_margin"):
            if not 0 < getattr(self, name) <= 1:
                raise ValueError(f"{name} must be in (0, 1], got {getattr(self, name)!r}")
        if not 0 <= self.displacement_weight < 1:
            raise ValueError(f"displacement_weight must be in [0, 1), got {self.displacement_weight!r}")
        if not 0 < self.displacement_filter_weight < 1:
            raise ValueError(f"displacement_filter_weight must be in (0, 1), got {self.displacement_filter_weight!r}")
        if isinstance(self.displacement_filter_recent, bool) or not isinstance(self.displacement_filter_recent, int) \
                or self.displacement_filter_recent < 0:
            raise ValueError(f"displacement_filter_recent must be an int >= 0, got {self.displacement_filter_recent!r}")
        if self.displacement_filter and not (self.kidnap_detection and self.certain_pose) or \
                self.displacement_filter and self.pose_tracking:
            raise ValueError("displacement_filter needs kidnap_detection and certain_pose (one state per pose), and "
                             "not pose_tracking (a slip changes the offset it tracks)")
        if not 0 < self.door_noise < 0.5:
            raise ValueError(f"door_noise must be in (0, 0.5), got {self.door_noise!r}")
        for name in ("slip", "colour_noise"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value < 1:
                raise ValueError(f"{name} must be a probability in [0, 1), got {value!r}")
        if not 0 < self.door_forgetting <= 1:
            raise ValueError(f"door_forgetting must be in (0, 1], got {self.door_forgetting!r}")
        if isinstance(self.max_slips, bool) or not isinstance(self.max_slips, int) or self.max_slips < 0:
            raise ValueError(f"max_slips must be an int >= 0, got {self.max_slips!r}")
        if self.pose_tracking and not (self.kidnap_detection and self.certain_pose):
            raise ValueError("pose_tracking needs kidnap_detection and certain_pose (it infers the pose that "
                             "kidnap detection then checks, one state per pose)")
        if self.goal_colour is not None and (isinstance(self.goal_colour, bool)
                                             or not isinstance(self.goal_colour, int) or self.goal_colour < 0):
            raise ValueError(f"goal_colour must be None or an int >= 0, got {self.goal_colour!r}")
        if not self.goal_preference > 0:
            raise ValueError(f"goal_preference must be > 0, got {self.goal_preference!r}")


SWITCHES = ("imagine_known_links", "sparse_transitions", "accumulate_colour_counts", "certain_pose",
            "imagine_at_start", "kidnap_detection", "support_floor", "seek_frontier", "mmp_shared_window",
            "goal_preference", "lost_view_limit", "displacement_filter", "settle_on_goal", "goal_search")
"""The fields in which ``IMPROVED`` departs from ``PAPER``, in the order of the ablation ladder."""

MAP_SWITCHES = ("sparse_transitions", "accumulate_colour_counts", "certain_pose")
"""The switches that decide how a map's tables are held: a saved map is only used with the values it was
made with (``NavigationAgent(model=...)`` checks)."""

PAPER = NavigationConfig()
"""The authors' agent, rule for rule (``docs/paper_agent.md``): their rates, priors, imagination, learning of
``A`` and ``B``, fixed-point inference, the 145 policies, precisions and action choice."""

IMPROVED = NavigationConfig(imagine_known_links=True, sparse_transitions=True, accumulate_colour_counts=True,
                            certain_pose=True, imagine_at_start=True, kidnap_detection=True, support_floor=1e-9,
                            mmp_shared_window=True, goal_preference=4.0, seek_frontier=True, lost_view_limit=256,
                            displacement_filter=True, settle_on_goal=True, goal_search=True)
"""Our agent: every switch of :data:`SWITCHES` on (``benchmarks/ablation.py`` measures each beside ``PAPER``)."""

ROBUST = replace(IMPROVED, pose_tracking=True, slip=0.1, colour_noise=0.05, door_forgetting=0.1,
                 displacement_filter=False)
"""``IMPROVED`` with the pose a hidden variable (``pose_tracking``), assuming moves slip with probability 0.1
and colours are misread with probability 0.05, and forgetting a door the door sense contradicts
(``door_forgetting``), without the ``displacement_filter`` (its offset is rigid, a slip breaks it): the
agent for worlds with uncertainty (`benchmarks/noise.py`
measures it beside ``IMPROVED`` and ``PAPER``, in noiseless worlds too)."""

EXPLORER = replace(IMPROVED, use_param_info_gain=True)
"""``IMPROVED`` with the novelty of the colour counts scored too, so that a room whose colour is unknown draws
the agent more than a transition it has only imagined (within a step or two of ``IMPROVED``)."""
