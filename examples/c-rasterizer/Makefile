# Builds build/softrast (or $(BUILD)/softrast). Equivalent without make:
#   mkdir -p build && cc -O2 -std=c99 -Wall -o build/softrast src/softrast.c src/json.c -lm
CC ?= cc
CFLAGS ?= -O2 -std=c99 -Wall -Wextra
BUILD ?= build
SOURCES = src/softrast.c src/json.c

$(BUILD)/softrast: $(SOURCES) src/json.h
	mkdir -p $(BUILD)
	$(CC) $(CFLAGS) -o $@ $(SOURCES) -lm

clean:
	rm -rf $(BUILD)

.PHONY: clean
