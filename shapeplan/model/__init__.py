"""The model floor: a robot's description, read and stood on the ground, as a :class:`~shapeplan.model.system.System`.

Owns reading and validating the URDF (:mod:`.description`; its text, links, joints and the text
for Pinocchio in :mod:`.urdf_reader`, :mod:`.urdf_links`, :mod:`.urdf_joints`,
:mod:`.urdf_normalisation`; the result, :mod:`.parsed_urdf`), the sidecar (:mod:`.spec`), locked
joints (:mod:`.locking`), CAD offsets (:mod:`.cad_offsets`), finding the ground contact
(:mod:`.contact`; the free body, the shapes that roll, a sliding contact and the hints in
:mod:`.free_root`, :mod:`.contact_shapes`, :mod:`.sliding_contact`, :mod:`.contact_hints`) and
re-rooting the model there (:mod:`.ground`), loading (:mod:`.loading`),
the external/shape split and the change of input coordinates (:mod:`.structure`), the System and
its dynamics (:mod:`.system`, :mod:`.joint_space`), the output-form constraint (:mod:`.output_form`),
the thread policy (:mod:`.threads`), a two-wheeler's poses in the plane as configurations
(:mod:`.plane_poses`) and the bundled robots (:mod:`.robots`).

May import: :mod:`shapeplan.errors`, :mod:`shapeplan.formatting`, :mod:`shapeplan.validation`.
Nothing above it (properties, planning, loop, view, cli).
"""
