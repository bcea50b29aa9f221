# Host build of the example firmware loop against the committed controller.
CC     = cc
CFLAGS = -std=c99 -O2 -Wall -Wextra -Werror -pedantic
CTL    = ../nankai_2dof

.PHONY: all run clean
all: firmware_loop

firmware_loop: firmware_loop.c $(CTL)/fjr_controller.c $(CTL)/fjr_controller.h
	$(CC) $(CFLAGS) -I $(CTL) firmware_loop.c $(CTL)/fjr_controller.c -o $@ -lm

run: firmware_loop
	./firmware_loop

clean:
	rm -f firmware_loop
