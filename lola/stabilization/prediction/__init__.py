r"""Dynamic prediction models of the trajectory adaptation (paper 5.1, Fig. 5; 6.3.2).

Model
-----
Three point masses (upper body ``m_b``, one per foot ``m_f``; the masses of
:class:`lola.planning.three_mass.ThreeMassModel`) move on their ideal trajectories
``T r_i(t)`` in the planning frame T, which rotates with the robot's upper body. Frame T
(see :class:`lola.planning.prediction_trajectories.PredictionTrajectories`): origin on the
ground under the stance foot's mid sole, x along the upper body's heading, z up. The foot
contacts are one point per foot at the middle of the sole (``T c_f(t)``, rigidly attached
to the foot), with a unilateral linear spring-damper acting along z of the inertial frame I.

Unactuated DoFs, planar model (one per direction, x sagittal with coordinate ``h = x``, y
frontal with ``h = y``; translation along h neglected): ``q = [z, φ]``. ``φ`` is the
inclination, positive when the upper body tilts toward +h (so ``φ_x`` = pitch forward,
``φ_y`` = roll toward +y, i.e. minus the roll angle about x). A point ``r = (a, b)``
(horizontal, vertical) of T is in I at

    p = R(φ) r + z e_z,    R(φ) = [[c, s], [-s, c]],  c = cos φ, s = sin φ,

so ``p = (u_h, u_z + z)`` with ``u = R r = (c a + s b, -s a + c b)``. With
``R' = dR/dφ`` (``R'' = -R``, ``R'^T R = [[0, -1], [1, 0]]``) and ``w = R' r = (u_z, -u_h)``
(``|w| = |r|``):

    ṗ = R ṙ + φ̇ w + ż e_z
    p̈ = R r̈ + 2 φ̇ R' ṙ + φ̈ w − φ̇² u + z̈ e_z .

Projecting Newton's law of every mass on the DoFs (d'Alembert / Kane: the Jacobian of
``p`` is ``[e_z, w]``) gives eq. (1), ``M_p q̈ + h_p = λ_p + T_s``, with

    M_p = [[Σ m_i,          −Σ m_i u_h,i ],
           [−Σ m_i u_h,i,    Σ m_i |r_i|²]]
    h_z = Σ m_i (−s ä_i + c b̈_i − 2 φ̇ (c ȧ_i + s ḃ_i) + φ̇² (s a_i − c b_i) + g)
    h_φ = Σ m_i (b_i ä_i − a_i b̈_i + 2 φ̇ (a_i ȧ_i + b_i ḃ_i) − g u_h,i)
    λ_p = [Σ F_f, −Σ F_f u_h(c_f)]           (vertical contact forces F_f at c_f)
    T_s = [0, sat(−k_p φ − k_d φ̇, T_max min(1, Σ F_f / (M g))) + τ_d]

(``τ_d`` an optional constant disturbance torque, e.g. the observer's estimate). The
saturation limit of the contact force control's torque scales with the normal force
(the CoP can only move inside the feet), so there is no stabilising torque without
ground contact (otherwise a prediction that leaves the ground would look stable). The
contact force of foot f, with penetration ``δ = g_f − p_z(c_f)`` below its ground height
``g_f`` and ``δ̇ = −ṗ_z(c_f)``, is ``F_f = max(0, k_c δ + d_c δ̇)`` if ``δ > 0``, else 0
(``bilateral=True`` drops both conditions; for tests). Every contact is a separate spring
per foot; ``k_c``, ``d_c`` per foot (:func:`default_sole_contact`).

Spatial model (6.3.2, eq. 13): ``q_s = [z, φ_x, φ_y]`` with
``R = R_y(φ_x) R_x(−φ_y)`` (reduces to the planar rotations when the other angle is 0),
``p = R r + z e_z``, Jacobian ``J = [e_z, R_1 r, R_2 r]`` (``R_k = ∂R/∂φ_k``), and

    M_s = Σ m_i J_iᵀ J_i,
    h_s = Σ m_i J_iᵀ (R r̈_i + 2 Σ_k φ̇_k R_k ṙ_i + Σ_kl φ̇_k φ̇_l R_kl r_i + g e_z),
    λ_s = Σ_f J(c_f)ᵀ F_f e_z,    T_s = [0, T_s,x, T_s,y].

Swing-foot modification (eq. 2, :mod:`lola.planning.quintic`): the horizontal
offset (x, y in T) of each foot is a quintic that is linear in the modified foot's target
``ΔL``; both the foot mass and its contact point move with it. With the controller's
landing compensation (a swinging foot's target turned by the inclination about the stance
foot, so that it lands flat and where planned on the tilted robot) the foot's points are
turned by −θ(t) about the stance contact
(:func:`landing_compensation.landing_compensation_angles`: θ follows the inclination
extrapolated with its rate, then leaks after touch-down, and a foot that landed just before
a new plan keeps it), and the contact point's offset turns with it
(:func:`landing_compensation.contact_rotation`), so a lengthened step lands on the model's
ground instead of below it.

Integration: fixed-step RK4 (default) or semi-implicit Euler in numba. The ideal
trajectories are first resampled at the half steps of the horizon (one pass), so every
simulation of the Newton iterations only does arithmetic.

Modules: :mod:`config` (parameters), :mod:`resampling` (the ideal trajectories and the
foot modifications at the horizon's half steps), :mod:`contact` (contact force and
saturated stabilizer torque), :mod:`landing_compensation`, :mod:`planar` and
:mod:`spatial` (the models' kernels) and :mod:`problem` (:class:`PredictionProblem`, the
models prepared for one decision time).
"""
