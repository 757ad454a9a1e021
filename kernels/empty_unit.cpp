// Translation unit for a library folder that holds no code yet (CMake needs one source per library).
